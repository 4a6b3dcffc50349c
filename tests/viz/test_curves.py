"""rtmr curves: learning curves drawn from run folders' in-training evaluations."""

import json

import pytest

from rtmr.core.validation import ConfigError
from rtmr.viz.plots import plot_runs


def write_records(run, seeds, values, boundary=200):
    run.mkdir(parents=True)
    lines = [{"kind": "stage", "step": 0, "stage": 0, "delay": 2, "seed": s, "event": "start"} for s in seeds]
    lines += [{"kind": "stage", "step": boundary, "stage": 1, "delay": 20, "seed": s, "event": "start"} for s in seeds]
    for seed, series in zip(seeds, values):
        lines += [{"kind": "eval", "step": 100 * i, "stage": 0, "delay": 2, "seed": seed, "eval/success_rate": v,
                   "eval/plans_per_episode": 2 * v} for i, v in enumerate(series)]
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in lines) + "\n")


def test_curves_of_runs_with_several_seeds_and_of_a_run_still_training(tmp_path, monkeypatch):
    from rtmr.viz import plots

    write_records(tmp_path / "a", [0, 1], [[0.1, 0.5, 0.9], [0.2, 0.4, 0.8]])
    write_records(tmp_path / "b", [0], [[0.0, 0.3]])  # fewer evaluations so far
    drawn = {}
    real = plots.plot_learning_curves
    monkeypatch.setattr(plots, "plot_learning_curves",
                        lambda curves, path, title, ylabel, stage_boundaries: drawn.update(
                            curves=curves, ylabel=ylabel, boundaries=stage_boundaries) or real(
                            curves, path, title, ylabel, stage_boundaries))
    out = plot_runs([tmp_path / "a", tmp_path / "b"], tmp_path / "c.png", labels=["A", "B"], metric="plans_per_episode")
    assert out.exists() and out.stat().st_size > 0
    assert drawn["curves"]["A"] == [([0, 100, 200], [0.2, 1.0, 1.8]), ([0, 100, 200], [0.4, 0.8, 1.6])]
    assert drawn["curves"]["B"] == [([0, 100], [0.0, 0.6])]
    assert drawn["boundaries"] == [200] and drawn["ylabel"].startswith("plans_per_episode")
    plot_runs([tmp_path / "a", tmp_path / "b"], tmp_path / "d.png", labels=["A", "B"], start=100)
    assert drawn["curves"]["A"] == [([100, 200], [0.5, 0.9]), ([100, 200], [0.4, 0.8])]  # step 0 left out
    assert drawn["curves"]["B"] == [([100], [0.3])]


def test_a_metric_no_run_recorded_is_refused_by_name(tmp_path):
    write_records(tmp_path / "a", [0], [[0.1]])
    with pytest.raises(ConfigError, match="'mean_length'"):
        plot_runs([tmp_path / "a"], tmp_path / "c.png", metric="mean_length")
    with pytest.raises(ConfigError, match="'success_rate' from step 1 on"):
        plot_runs([tmp_path / "a"], tmp_path / "c.png", start=1)  # its only evaluation is at step 0
    with pytest.raises(ConfigError, match="start=-1 is not allowed"):
        plot_runs([tmp_path / "a"], tmp_path / "c.png", start=-1)
    with pytest.raises(ConfigError, match="one label per run"):
        plot_runs([tmp_path / "a"], tmp_path / "c.png", labels=["A", "B"])
    with pytest.raises(ConfigError, match="no such run folder"):
        plot_runs([tmp_path / "missing"], tmp_path / "c.png")
    assert not (tmp_path / "c.png").exists()


def test_a_long_figure_title_is_wrapped_without_losing_words(tmp_path):
    from rtmr.viz.plots import plot_metrics, wrap_title

    note = "Preset `medium`, Warehouse-v2 (seeds 0-2 from one source, the rest from another), " * 4
    title = f"Warehouse: mean ± 95% CI over seeds\n{note.strip()}"
    wrapped = wrap_title(title, 60)
    assert all(len(line) <= 60 for line in wrapped.split("\n")) and wrapped.count("\n") > title.count("\n")
    assert wrapped.split() == title.split()
    panel = {"title": "Success Rate", "unit": "%", "means": [50.0], "half_widths": [5.0], "paper_means": [None],
             "paper_half_widths": [None]}
    plot_metrics(["full"], [panel], str(tmp_path / "m.png"), title)
    assert (tmp_path / "m.png").stat().st_size > 5_000


@pytest.mark.parametrize("num_panels", [1, 3])
@pytest.mark.parametrize("title_lines", [1, 5])
def test_metrics_figure_stacks_title_legend_and_panels_without_overlap_or_gap(num_panels, title_lines):
    import matplotlib.pyplot as plt

    from rtmr.viz.plots import _extent, metrics_figure

    methods = ["freeze", "avoid", "fixed-clock-20", "full"]
    panel = {"title": "Success Rate", "unit": "%", "means": [94.0, 93.0, 95.0, 100.0],
             "half_widths": [1.0, 1.0, None, 2.0], "paper_means": [68.9, 79.0, 90.3, None],
             "paper_half_widths": [1.2, 2.8, 0.6, None]}
    title = "\n".join(f"line {i} of the title" for i in range(title_lines))
    fig = metrics_figure(methods, [panel] * num_panels, title)
    fig.canvas.draw()
    heading = next(t for t in fig.texts if t.get_text() == title)
    (key,) = fig.legends
    tops = [ax.get_tightbbox(fig.canvas.get_renderer()).transformed(fig.transFigure.inverted()).y1 for ax in fig.axes]
    title_box, key_box = _extent(fig, heading), _extent(fig, key)
    assert title_box.y1 <= 1.0 and key_box.y1 <= title_box.y0, "the legend overlaps the title"
    assert 0.0 <= key_box.x0 and key_box.x1 <= 1.0, "the legend runs off the figure"
    assert max(tops) <= key_box.y0, "a panel overlaps the legend"
    assert key_box.y0 - min(tops) < 0.08, "a gap is left between the legend and the panels"
    plt.close(fig)


def test_mean_band_draws_the_mean_and_a_student_t_band_only_with_two_seeds():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rtmr.eval.stats import mean_ci
    from rtmr.viz.plots import mean_band

    fig, ax = plt.subplots()
    mean_band(ax, [1, 2], [[1.0, 3.0], [2.0, 6.0]], "red", "two seeds")
    line, = ax.get_lines()
    assert list(line.get_ydata()) == [2.0, 4.0] and line.get_label() == "two seeds"
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    h1, h2 = mean_ci([1.0, 3.0]).half_width, mean_ci([2.0, 6.0]).half_width  # h2 > h1: the second point's band is wider
    assert np.isclose(band.max(), 4.0 + h2) and np.isclose(band.min(), 4.0 - h2)
    assert np.isclose(band, 2.0 + h1).any() and np.isclose(band, 2.0 - h1).any()
    mean_band(ax, [1, 2], [[1.0], [2.0]], "blue", "one seed")
    assert len(ax.collections) == 1  # no band for one seed
    plt.close(fig)


def test_a_stage_boundary_keeps_both_evaluations_and_the_curve_jumps_there(tmp_path, monkeypatch):
    """At a stage's end and the next one's start the same policy is evaluated at two δ on one step:
    both are kept (the closing first) and each stage is interpolated on its own, so the mean jumps
    at the shared step instead of the later value hiding the earlier."""
    import matplotlib.axes

    from rtmr.viz import plots

    run = tmp_path / "a"
    run.mkdir()
    lines = []
    for seed, (closing, opening) in ((0, (0.9, 0.5)), (1, (0.7, 0.3))):
        lines += [{"kind": "eval", "step": 0, "stage": 0, "seed": seed, "eval/success_rate": 0.1},
                  {"kind": "eval", "step": 200, "stage": 1, "seed": seed, "eval/success_rate": opening},
                  {"kind": "eval", "step": 200, "stage": 0, "seed": seed, "eval/success_rate": closing},
                  {"kind": "eval", "step": 300 + 50 * seed, "stage": 1, "seed": seed, "eval/success_rate": 0.6}]
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in lines) + "\n")
    drawn = []
    real_plot = matplotlib.axes.Axes.plot
    monkeypatch.setattr(matplotlib.axes.Axes, "plot", lambda ax, x, y, **kw: drawn.append((list(x), list(y)))
                        or real_plot(ax, x, y, **kw))
    curves = {}
    real = plots.plot_learning_curves
    monkeypatch.setattr(plots, "plot_learning_curves", lambda c, *a, **kw: curves.update(c) or real(c, *a, **kw))
    plot_runs([run], tmp_path / "c.png", labels=["A"])
    assert curves["A"][0] == ([0, 200, 200, 300], [0.1, 0.9, 0.5, 0.6])  # stage order, though written the other way
    (x, y), = drawn
    # Stage 0 on [0, 200]; stage 1 on [200, 300], the common range of the seeds (seed 1 goes on to 350).
    assert x == [0.0, 200.0, 200.0, 300.0]
    assert y == pytest.approx([0.1, 0.8, 0.4, 0.6 * 0.5 + (0.3 + (0.6 - 0.3) * 100 / 150) * 0.5])


def test_a_reproductions_method_folder_is_one_run_of_all_its_seeds(tmp_path, monkeypatch):
    from rtmr.viz import plots

    write_records(tmp_path / "full" / "seed0", [0], [[0.1, 0.5]])
    write_records(tmp_path / "full" / "seed1", [1], [[0.3, 0.7]])
    curves = {}
    real = plots.plot_learning_curves
    monkeypatch.setattr(plots, "plot_learning_curves", lambda c, *a, **kw: curves.update(c) or real(c, *a, **kw))
    # a run a resumed reproduction set aside (interrupted before its first checkpoint): the same
    # seed's records, not one of the method's runs; seed10 sorts after seed1
    write_records(tmp_path / "full" / "seed0.incomplete-1798168136", [0], [[0.9, 0.9]])
    write_records(tmp_path / "full" / "seed10", [10], [[0.2, 0.6]])
    plot_runs([tmp_path / "full"], tmp_path / "c.png")
    assert curves["full"] == [([0, 100], [0.1, 0.5]), ([0, 100], [0.3, 0.7]), ([0, 100], [0.2, 0.6])]
    with pytest.raises(ConfigError, match="no in-training evaluation"):
        plot_runs([tmp_path], tmp_path / "d.png")  # seed folders two levels down are not searched


def test_plan_bit_collapses_are_found_in_stage_order_with_the_step_it_asked_again(tmp_path):
    from rtmr.train.records import plan_bit_collapses
    from rtmr.viz.commands import collapse_report

    plans = [(0, 0, 2, 300.0), (100, 0, 2, 0.0), (200, 0, 2, 0.01), (200, 1, 10, 3.0), (300, 1, 10, 0.04),
             (300, 2, 20, 0.0)]  # the second collapse crosses a stage boundary and never ends
    records = [{"kind": "eval", "step": step * 11_000, "stage": stage, "delay": delay, "seed": 3,
                "eval/plans_per_episode": value} for step, stage, delay, value in reversed(plans)]
    records.append({"kind": "eval", "step": 1_100_000, "stage": 0, "delay": 2, "seed": 4, "eval/plans_per_episode": 2.0})
    m = 11_000
    assert plan_bit_collapses(records, 3) == [(100 * m, 200 * m, 2, 200 * m), (300 * m, 300 * m, 10, None)]
    assert plan_bit_collapses(records, 3, below=0.005) == [(100 * m, 100 * m, 2, 200 * m), (300 * m, 300 * m, 20, None)]
    assert plan_bit_collapses(records, 4) == []
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in records) + "\n")
    assert collapse_report([str(run)], ["full"], 0.05) == [
        "In-training evaluations asking for under 0.05 plans an episode (a collapsed plan bit):",
        "  full seed 3: 1.1-2.2 M steps (δ = 2), asking again from 2.2 M; 3.3 M steps (δ = 10), not asking again",
        "  full seed 4: none"]
    from rtmr.viz.commands import curves

    with pytest.raises(ConfigError, match="collapse=-1 is not allowed"):
        curves((str(run),), out=str(tmp_path / "c.png"), collapse=-1)
    assert not (tmp_path / "c.png").exists()
