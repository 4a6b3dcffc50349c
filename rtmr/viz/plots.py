"""Figures for the reproduction: the three metrics per method with confidence intervals, and
learning curves per method with a band over seeds. matplotlib is imported inside the functions."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from rtmr.eval.paper import METHOD_LABELS, PAPER_TABLES
from rtmr.eval.tables import COLUMNS, ENV_TITLES, aggregate, method_order


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_metrics(env: str, results: Mapping[str, Sequence[Mapping[str, float]]], path: str, subtitle: str = "") -> None:
    """Bar chart of success rate, collision rate and plans per episode per method.

    Bars are means over seeds with 95% Student-t intervals (the table's numbers); the paper's
    values are drawn as black diamonds with their own intervals.
    """
    plt = _pyplot()
    methods = method_order(list(results))
    fig, axes = plt.subplots(1, len(COLUMNS), figsize=(4.2 * len(COLUMNS), 4.2))
    x = np.arange(len(methods))
    for col, (ax, (key, title, scale, unit)) in enumerate(zip(axes, COLUMNS)):
        est = [aggregate(results[m])[key] for m in methods]
        means = [e.mean * scale for e in est]
        errs = [0.0 if math.isnan(e.half_width) else e.half_width * scale for e in est]
        colors = ["tab:green" if m == "full" else "tab:gray" for m in methods]
        ax.bar(x, means, yerr=errs, color=colors, capsize=4, label="rtmr (this run)")
        paper = [PAPER_TABLES.get(env, {}).get(m) for m in methods]
        px = [i for i, p in enumerate(paper) if p]
        if px:
            ax.errorbar(px, [paper[i][2 * col] for i in px], yerr=[paper[i][2 * col + 1] for i in px],
                        fmt="D", color="black", capsize=3, label="paper")
        ax.set_xticks(x, [METHOD_LABELS.get(m, m).replace(" While ", "\nwhile ").replace("Fixed Frequency ", "Fixed ") for m in methods],
                      rotation=60, ha="right", fontsize=8)
        ax.set_title(title)
        if unit == "%":
            ax.set_ylim(0, 100)
            ax.set_ylabel("% of episodes")
        else:
            ax.set_ylabel("planner calls per episode")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="upper right")
    fig.suptitle(f"{ENV_TITLES.get(env, env)}: mean ± 95% CI over seeds" + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_learning_curves(
    env: str,
    curves: Mapping[str, Sequence[tuple[Sequence[float], Sequence[float]]]],
    path: str,
    ylabel: str = "success rate",
    stage_boundaries: Sequence[float] = (),
    subtitle: str = "",
) -> None:
    """One line per method (mean over seeds) with a band from the lowest to the highest seed.

    Args:
        curves: method -> list over seeds of (env steps, value) sequences; seeds are interpolated
            onto the union of their step grids within their common range.
        stage_boundaries: env steps at which a curriculum stage starts (dashed lines).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    cmap = plt.get_cmap("tab10")
    for i, method in enumerate(method_order(list(curves))):
        seeds = [(np.asarray(s, float), np.asarray(v, float)) for s, v in curves[method] if len(s)]
        if not seeds:
            continue
        lo_end = max(s[0] for s, _ in seeds)
        hi_end = min(s[-1] for s, _ in seeds)
        grid = np.unique(np.concatenate([s for s, _ in seeds]))
        grid = grid[(grid >= lo_end) & (grid <= hi_end)]
        if grid.size == 0:
            continue
        ys = np.stack([np.interp(grid, s, v) for s, v in seeds])
        color = cmap(i % 10)
        ax.plot(grid, ys.mean(0), color=color, label=f"{METHOD_LABELS.get(method, method)} (n={len(seeds)})")
        if len(seeds) > 1:
            ax.fill_between(grid, ys.min(0), ys.max(0), color=color, alpha=0.15)
    for b in stage_boundaries:
        ax.axvline(b, color="black", ls="--", lw=0.8, alpha=0.6)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{ENV_TITLES.get(env, env)}: learning curves (band: min–max over seeds)" + (f"\n{subtitle}" if subtitle else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
