import math

import numpy as np
import pytest
from scipy import stats

from rtmr.eval.stats import mean_ci
from rtmr.eval.tables import csv_table, markdown_table


@pytest.mark.parametrize("values", [[0.9, 0.92, 0.95], [1.0, 2.0, 4.0, 8.0, 16.0], list(np.linspace(0, 1, 20))])
def test_ci_matches_scipy(values):
    est = mean_ci(values)
    lo, hi = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    assert est.mean == pytest.approx(np.mean(values))
    assert est.half_width == pytest.approx((hi - lo) / 2)
    assert est.n == len(values)


def test_ci_of_one_value_is_undefined_and_of_none_is_an_error():
    assert math.isnan(mean_ci([0.5]).half_width)
    with pytest.raises(ValueError):
        mean_ci([])


FIXTURE = {
    "full": [
        {"success_rate": 0.9, "collision_rate": 0.1, "plans_per_episode": 2.0},
        {"success_rate": 0.8, "collision_rate": 0.2, "plans_per_episode": 3.0},
    ],
    "freeze": [
        {"success_rate": 0.5, "collision_rate": 0.5, "plans_per_episode": 1.0},
        {"success_rate": 0.5, "collision_rate": 0.5, "plans_per_episode": 1.0},
    ],
}


def test_markdown_table_is_exactly_the_paper_layout():
    # t_{0.975, 1} = 12.706; s = 0.0707 -> half-width 0.6353 for the success rate of "full"
    got = markdown_table("warehouse", FIXTURE, footer="preset smoke")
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


def test_csv_table():
    lines = csv_table("evade", FIXTURE).splitlines()
    assert lines[0].startswith("env,method,seeds,success_rate_mean,success_rate_ci95")
    assert lines[1].startswith("evade,freeze,2,50.0000,0.0000,50.0000,0.0000,1.0000,0.0000,74.03,2.13")
    assert lines[2].startswith("evade,full,2,85.0000,63.5310")


def test_metric_panels_give_no_interval_for_one_seed_and_the_figure_draws_none(tmp_path):
    from matplotlib import pyplot as plt

    from rtmr.eval.tables import metric_panels
    from rtmr.viz import plots

    one = {"success_rate": 0.5, "collision_rate": 0.3, "timeout_rate": 0.2, "plans_per_episode": 2.0}
    results = {"full": [{**one, "success_rate": 0.6}, {**one, "success_rate": 0.8}], "freeze": [one]}
    methods, panels = metric_panels("warehouse", results)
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
