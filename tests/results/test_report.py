"""Tables 1 and 2 from results rows: the paper's layout, its CSV and its figure's panels."""

import math

import numpy as np
import pytest
from scipy import stats

from rtmr.results import report, table
from rtmr.testing.runs import results_row

ROWS = [results_row("full", 0, 0.9, plans=2.0), results_row("full", 1, 0.8, plans=3.0),
        results_row("freeze", 0, 0.5, plans=1.0), results_row("freeze", 1, 0.5, plans=1.0)]


def test_the_paper_layout_is_exactly_the_papers_with_one_writer():
    # t_{0.975, 1} = 12.706; s = 0.0707 -> half-width 0.6353 for the success rate of "full"
    got = report.paper_layout(table.frame(ROWS), footer="preset smoke")
    want = (
        "### Warehouse\n"
        "\n"
        "| Experiment | Success Rate ↑ | Collision Rate ↓ | Plans/Ep. ↓ | Paper: Success Rate ↑ | Paper: Collision Rate ↓ | Paper: Plans/Ep. ↓ |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n"
        "| Freeze While Planning | 50.00 ± 0.00% | 50.00 ± 0.00% | 1.00 ± 0.00 | 68.86 ± 1.16% | 31.98 ± 1.18% | 2.69 ± 0.09 |\n"
        "| Full Method | 85.00 ± 63.53% | 15.00 ± 63.53% | 2.50 ± 6.35 | 92.36 ± 0.84% | 8.87 ± 0.68% | 2.41 ± 0.10 |\n"
        "\n"
        "preset smoke\n"
    )
    assert got == want


def test_a_tie_is_rounded_once_from_the_exact_mean():
    # 94.375 exactly: the mean of whole counts over 2048 episodes, rounded once (half to even) to 94.38
    rows = [results_row("full", s, k / 2048) for s, k in enumerate((1926, 1931, 1960, 1930, 1917))]
    assert "| Full Method | 94.38 ± " in report.paper_layout(table.frame(rows))


def test_every_reading_of_fixed_n_stands_beside_the_papers_fixed_frequency_n():
    rows = [results_row("fixed-10", 0), results_row("fixed-clock-10", 0), results_row("freeze", 0)]
    md = report.paper_layout(table.frame(rows))
    assert md.count("90.02 ± 1.11%") == 2
    assert md.index("Freeze") < md.index("Fixed Frequency (10) |") < md.index("Fixed Frequency (10, after arrival)")


def test_csv_table():
    rows = [{**r, "env": "Evade-v2"} for r in ROWS]
    lines = report.paper_layout_csv(table.frame(rows)).splitlines()
    assert lines[0].startswith("env,method,seeds,success_rate_mean,success_rate_ci95")
    assert lines[1].startswith("Evade-v2,freeze,2,50.0000,0.0000,50.0000,0.0000,1.0000,0.0000,74.03,2.13")
    assert lines[2].startswith("Evade-v2,full,2,85.0000,63.5310")


def test_metric_panels_give_no_interval_for_one_seed_and_the_figure_draws_none(tmp_path):
    from matplotlib import pyplot as plt

    from rtmr.viz import plots

    rows = [results_row("full", 0, 0.6, 0.2), results_row("full", 1, 0.8, 0.2), results_row("freeze", 0, 0.5, 0.2)]
    methods, panels = report.metric_panels(table.frame(rows))
    assert methods == ["freeze", "full"]
    success = panels[0]
    assert success["half_widths"][0] is None  # one seed: no interval, not a zero-width one
    assert success["half_widths"][1] == pytest.approx(stats.t.ppf(0.975, 1) * np.std([60, 80], ddof=1) / math.sqrt(2))

    drawn = {}
    savefig = plt.Figure.savefig

    def keep(fig, *args, **kwargs):  # look at the figure as it is written
        drawn["fig"] = fig
        savefig(fig, *args, **kwargs)

    plt.Figure.savefig = keep
    try:
        plots.plot_metrics(methods, panels, str(tmp_path / "m.png"), "t")
    finally:
        plt.Figure.savefig = savefig
    fig = drawn["fig"]
    ax = fig.axes[0]
    hatched = [bar.get_hatch() for bar in ax.patches[:2]]
    assert hatched == ["//", None]
    bars = [c for c in ax.containers if hasattr(c, "has_yerr") and c.has_yerr]
    (errorbar,) = [c for c in bars if c.get_label() != "paper"]
    segments = errorbar.lines[2][0].get_segments()
    assert len(segments) == 1 and segments[0][:, 0].tolist() == [1.0, 1.0]  # only full's bar has one
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "one seed: no interval" in labels
    assert (tmp_path / "m.png").stat().st_size > 5_000
