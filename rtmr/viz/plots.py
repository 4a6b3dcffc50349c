"""Figures: the three metrics per method with confidence intervals, and learning curves (per method
or per run folder) with a band over seeds. They draw what they are given; matplotlib is imported
inside the functions."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rtmr.train.methods import method_label, method_order


def title_chars(width_in: float, fontsize: float) -> int:
    """About how many characters of ``fontsize`` points fit across ``width_in`` inches."""
    return int(width_in * 72 / (0.6 * fontsize))


def wrap_title(title: str, width: int) -> str:
    """``title`` with each of its lines wrapped at ``width`` characters, so none runs off the figure;
    only at spaces, so a name such as ``fixed-clock-20`` stays whole."""
    return "\n".join(textwrap.fill(line, width, break_on_hyphens=False) if line else line for line in title.split("\n"))


def _extent(fig, artist):
    """A drawn ``artist``'s bounding box in figure coordinates (0 to 1 across and up the figure)."""
    return artist.get_window_extent(fig.canvas.get_renderer()).transformed(fig.transFigure.inverted())


def head_and_fit(fig, title: str, fontsize: float = 10, legend: tuple | None = None) -> None:
    """Lay out ``fig``: ``title`` at the top, wrapped to the figure's width; then ``legend`` =
    (handles, labels, font size) under it in one row (one column if a row is wider than the
    figure); then the axes fitted into the rest. Each is placed from the measured extent of the one
    above, so a title of any length neither overlaps the legend nor leaves a gap above the axes.
    The title is figure text, not a suptitle, for which ``tight_layout`` would make room a second
    time."""
    title = wrap_title(title, title_chars(fig.get_figwidth(), fontsize))
    heading = fig.text(0.5, 0.99, title, fontsize=fontsize, ha="center", va="top")
    below = _extent(fig, heading).y0 - 0.01
    if legend is not None:
        handles, labels, size = legend
        for ncol in (len(handles), 1):
            key = fig.legend(handles, labels, fontsize=size, loc="upper center", ncol=ncol, bbox_to_anchor=(0.5, below))
            if _extent(fig, key).width <= 0.98:
                break
            key.remove()
        below = _extent(fig, key).y0 - 0.01
    fig.tight_layout(rect=(0, 0, 1, below))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def mean_band(ax, x: Sequence[float], values: Sequence[Sequence[float]], color: Any, label: str, style: str = "-",
              alpha: float = 0.15) -> None:
    """The mean over seeds of ``values`` ([points][seeds]) against ``x``, with its 95 % Student-t
    band (``rtmr.eval.stats.mean_ci``) where there are at least two seeds."""
    from rtmr.eval.stats import mean_ci

    stats = [mean_ci(list(v)) for v in values]
    m = np.array([e.mean for e in stats])
    ax.plot(x, m, style, color=color, label=label)
    if all(len(v) > 1 for v in values):
        h = np.array([e.half_width for e in stats])
        ax.fill_between(x, m - h, m + h, color=color, alpha=alpha)


def plot_metrics(methods: Sequence[str], panels: Sequence[Mapping], path: str, title: str) -> None:
    """``metrics_figure`` written to the PNG ``path``."""
    plt = _pyplot()
    fig = metrics_figure(methods, panels, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def metrics_figure(methods: Sequence[str], panels: Sequence[Mapping], title: str):
    """A matplotlib figure of bar charts, one panel per metric: our means with 95% intervals per
    method, the paper's as black diamonds with their own intervals. A bar at the axis' end (0 or 100 %) carries its value,
    so a clipped bar cannot pass for a missing one. A method with one seed has no interval: its bar
    has no error bar (not a zero-width one) and is hatched, and the legend says so.

    Args:
        methods: method names in row order.
        panels: per metric, {"title", "unit" ("%" or ""), "means", "half_widths", "paper_means",
            "paper_half_widths"} (lists over ``methods``; a half-width None where a method has one
            seed, a paper value None where the paper has none), as
            ``rtmr.results.report.metric_panels`` makes them.
        title: the figure's title (long lines are wrapped).
    """
    plt = _pyplot()
    width = 4.2 * len(panels)
    lines = wrap_title(title, title_chars(width, 10)).count("\n") + 1  # as head_and_fit will wrap it
    height = 4.2 + 0.25 * max(0, lines - 3)  # room for a long title, the panels keep their height
    fig, axes = plt.subplots(1, len(panels), figsize=(width, height))
    x = np.arange(len(methods))
    labels = [method_label(m).replace(" While ", "\nwhile ").replace("Fixed Frequency ", "Fixed ") for m in methods]
    for ax, panel in zip(np.atleast_1d(axes), panels):
        colors = ["tab:green" if m == "full" else "tab:gray" for m in methods]
        widths = panel["half_widths"]
        single = [w is None for w in widths]
        bars = ax.bar(x, panel["means"], color=colors)
        for bar, one in zip(bars, single):
            if one:
                bar.set_hatch("//")
        ex = [i for i, s in enumerate(single) if not s]
        if ex:
            ax.errorbar(ex, [panel["means"][i] for i in ex], yerr=[widths[i] for i in ex], fmt="none",
                        ecolor="black", elinewidth=1, capsize=4)
        px = [i for i, p in enumerate(panel["paper_means"]) if p is not None]
        if px:
            ax.errorbar(px, [panel["paper_means"][i] for i in px], yerr=[panel["paper_half_widths"][i] for i in px],
                        fmt="D", color="black", capsize=3, label="paper")
        if panel["unit"] == "%":
            ax.set_ylim(0, 100)
            ax.set_ylabel("% of episodes")
            for i, v in enumerate(panel["means"]):
                if v <= 0.5 or v >= 99.5:
                    ax.annotate(f"{v:.1f}", (i, min(max(v, 0), 100)), ha="center", va="bottom" if v < 50 else "top",
                                fontsize=7, xytext=(0, 2 if v < 50 else -2), textcoords="offset points")
        else:
            ax.set_ylim(bottom=0)  # a count: no negative axis where every mean is 0
            ax.set_ylabel("planner calls per episode")
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=8)
        ax.set_title(panel["title"])
        ax.grid(axis="y", alpha=0.3)
    from matplotlib.patches import Patch

    ours = [Patch(color="tab:gray", label="rtmr (this run): mean, 95% interval over seeds")]
    if any(w is None for panel in panels for w in panel["half_widths"]):
        ours.append(Patch(facecolor="tab:gray", hatch="//", label="one seed: no interval"))
    handles, legend = np.atleast_1d(axes)[0].get_legend_handles_labels()
    head_and_fit(fig, title, legend=(ours + handles, [h.get_label() for h in ours] + legend, 8))
    return fig


def _segments(steps: Sequence[float], values: Sequence[float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a curve where a step repeats: [(steps, values)] with strictly increasing steps in each."""
    steps, values = np.asarray(steps, float), np.asarray(values, float)
    cuts = np.flatnonzero(np.diff(steps) <= 0) + 1
    return list(zip(np.split(steps, cuts), np.split(values, cuts)))


def plot_learning_curves(
    curves: Mapping[str, Sequence[tuple[Sequence[float], Sequence[float]]]],
    path: str,
    title: str,
    ylabel: str = "success rate (evaluated at each stage's δ)",
    stage_boundaries: Sequence[float] = (),
) -> None:
    """One line per method or run (mean over seeds) with a band from the lowest to the highest seed.

    Args:
        curves: method (or any label) -> list over seeds of (env steps, value) sequences; seeds are
            interpolated onto the union of their step grids within their common range. A repeated step
            starts a new segment (a stage's closing and the next one's opening evaluation): each
            segment is interpolated on its own, and the line jumps at the shared step.
        path: the PNG to write.
        title: the figure's title.
        ylabel: what the values are.
        stage_boundaries: env steps at which a curriculum stage starts (dashed lines).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    cmap = plt.get_cmap("tab10")
    for i, method in enumerate(method_order(list(curves))):
        seeds = [_segments(s, v) for s, v in curves[method] if len(s)]
        grids, values = [], []
        for segment in range(min((len(s) for s in seeds), default=0)):
            parts = [s[segment] for s in seeds]
            lo_end, hi_end = max(s[0] for s, _ in parts), min(s[-1] for s, _ in parts)
            grid = np.unique(np.concatenate([s for s, _ in parts]))
            grid = grid[(grid >= lo_end) & (grid <= hi_end)]
            if grid.size:
                grids.append(grid)
                values.append(np.stack([np.interp(grid, s, v) for s, v in parts]))
        if not grids:
            continue
        grid, ys = np.concatenate(grids), np.concatenate(values, axis=1)
        color = cmap(i % 10)
        ax.plot(grid, ys.mean(0), color=color, label=f"{method_label(method)} (n={len(seeds)})")
        if len(seeds) > 1:
            ax.fill_between(grid, ys.min(0), ys.max(0), color=color, alpha=0.15)
    for b in stage_boundaries:
        ax.axvline(b, color="black", ls="--", lw=0.8, alpha=0.6)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_title(wrap_title(title, 100), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_runs(runs: Sequence[str | Path], out: str | Path, labels: Sequence[str] | None = None,
              metric: str = "success_rate", title: str | None = None, start: int = 0) -> Path:
    """Learning curves of run folders: each run's in-training evaluations of ``metric`` (``eval/<metric>``
    in ``metrics.jsonl``, e.g. ``success_rate``, ``plans_per_episode``), a band over its seeds, with
    its curriculum's stage boundaries. A run still training shows what it has recorded so far. A
    reproduction's method folder (``OUT/<env>/<method>``) is one run of all its ``seed<k>`` folders.
    ``start`` leaves out the evaluations before that step (an untrained policy's tens to hundreds of
    plans an episode flatten a plans curve at step 0).

        rtmr curves RUN [RUN ...] --out curves.png [--labels A B] [--metric plans_per_episode] [--start 1]
    """
    from rtmr.core.validation import ConfigError, check_int
    from rtmr.train.records import eval_curve, read_seed_records

    check_int("start", start, 0)
    missing = [str(r) for r in runs if not Path(r).is_dir()]
    if missing:
        raise ConfigError(f"runs={missing!r} is not allowed: no such run folder")
    if labels and len(labels) != len(runs):
        raise ConfigError(f"labels={list(labels)!r} is not allowed: give one label per run ({len(runs)})")
    labels = list(labels) if labels else [Path(r).name for r in runs]
    curves: dict[str, list[tuple[list[int], list[float]]]] = {}
    boundaries: set[int] = set()
    for run, label in zip(runs, labels):
        records = read_seed_records(Path(run))
        boundaries |= {r["step"] for r in records if r.get("kind") == "stage" and r.get("event") == "start" and r["step"] > 0}
        for seed in sorted({r["seed"] for r in records if r.get("kind") == "eval"}):
            steps, values = eval_curve(records, metric, seed, start)
            if steps:
                curves.setdefault(label, []).append((steps, values))
    if not curves:
        raise ConfigError(f"runs={[str(r) for r in runs]!r} is not allowed: they hold no in-training evaluation of "
                          f"{metric!r}" + (f" from step {start} on" if start else "") + ' (metrics.jsonl, kind "eval")')
    plot_learning_curves(curves, str(out), title or "learning curves (band: min–max over seeds)",
                         ylabel=f"{metric} (evaluated at each stage's δ)", stage_boundaries=sorted(boundaries))
    return Path(out)

