"""Figures of when, why and how often an agent plans (``rtmr analyze``), from ``rtmr.analysis.records``
records. matplotlib is imported inside the functions (``rtmr.viz.plots._pyplot``).

Every figure is titled with what it shows: env, method, preset, δ, mode and episodes. With several
records the methods are overlaid (one colour each) where that makes sense, and drawn side by side
where it does not (maps, timelines).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rtmr.envs.gridworld.geometry import CELL
from rtmr.analysis.records import OUTCOMES, Behaviour, last_steps, request_intervals
from rtmr.viz.plots import _pyplot, head_and_fit

OUTCOME_COLOURS = {"success": "tab:green", "collision": "tab:red", "timeout": "tab:orange"}
#: Bins with fewer steps than this are not drawn (their mean would be noise).
MIN_BIN = 50
#: Bottom of the log probability axis; rates of 0 are drawn on it.
FLOOR = 1e-3


def mode_name(meta: dict[str, Any]) -> str:
    return "deterministic" if meta.get("deterministic") else "sampled"


def run_label(meta: dict[str, Any]) -> str:
    """``fixed-20 (sampled)``, with the run's distinguishing name where several overlaid runs share a
    method (``full (deterministic) · medium-ahead``): what tells overlaid runs apart."""
    tag = meta.get("tag")
    return f"{meta.get('method')} ({mode_name(meta)})" + (f" · {tag}" if tag else "")


def world_label(meta: dict[str, Any]) -> str:
    """``Warehouse-v2``, or ``Warehouse-v2 (collision_refund=0.0 view_size=4)`` for a run trained
    with environment options: the world as trained, not only its registered name."""
    options = " ".join(f"{k}={v}" for k, v in sorted((meta.get("options") or {}).items()))
    return f"{meta.get('env')}" + (f" ({options})" if options else "")


def title(records: Sequence[Behaviour], what: str) -> str:
    """``what`` and the setting: world(s) · method(s) · preset · δ · mode · episodes
    (``head_and_fit`` wraps it to the figure's width)."""
    metas = [r.meta for r in records]
    def joined(key):
        return ", ".join(dict.fromkeys(str(m.get(key)) for m in metas))
    worlds = ", ".join(dict.fromkeys(world_label(m) for m in metas))
    methods = ", ".join(run_label(m) for m in metas)
    return (f"{what}\n{worlds} · {methods} · preset {joined('preset')} · δ={joined('delay')} · "
            f"{joined('episodes')} episodes")


def _binned(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bin centres, mean y, count) of the bins holding at least ``MIN_BIN`` values."""
    which = np.digitize(x, edges) - 1
    ok = (which >= 0) & (which < len(edges) - 1) & ~np.isnan(x)
    count = np.bincount(which[ok], minlength=len(edges) - 1)
    total = np.bincount(which[ok], weights=y[ok].astype(float), minlength=len(edges) - 1)
    keep = count >= MIN_BIN
    centres = 0.5 * (edges[:-1] + edges[1:])
    return centres[keep], total[keep] / np.maximum(count[keep], 1), count[keep]


def plot_request_probability(records: Sequence[Behaviour], path: str) -> None:
    """P(a^p = 1 | s) against plan age, against how far the goal moved since the plan's state,
    against the fraction of the plan's remaining path now under obstacles, and against the nearest
    obstacle's distance. Solid: the policy's own probability; dashed: the executed request rate
    (differs for fixed-N, whose schedule decides)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharey=True)
    axes = axes.reshape(-1)
    cmap = plt.get_cmap("tab10")
    max_age = max(int(np.max(r.steps["plan_age"], initial=1)) for r in records)
    panels = (
        ("plan_age", np.arange(0, min(max_age, 150) + 3, 2),
         "plan age (steps since the plan arrived; since reset before one)"),
        ("goal_moved", np.arange(0, 62, 4), "goal moved since the plan's state (world units; steps with a plan)"),
        ("plan_blocked", np.array([0, 1e-6, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0 + 1e-6]),
         "fraction of the remaining plan under obstacles"),
        ("obstacle_distance", np.arange(0, 82, 2), "nearest obstacle (centre distance, world units)"),
    )
    for i, r in enumerate(records):
        colour = cmap(i % 10)
        for ax, (field, edges, _) in zip(axes, panels):
            x = r.steps[field].astype(float)
            lines = ((r.steps["p_request"], "-", "P(request) of the policy"),
                     (r.steps["request"].astype(float), "--", "executed request rate (0 on the floor)"))
            for y, style, suffix in lines:
                c, m, _ = _binned(x, y, edges)
                m = np.maximum(m, FLOOR)  # a rate of 0 shows on the log axis's floor
                if c.size:
                    ax.plot(c, m, style, marker="o" if style == "-" else None, ms=3, color=colour,
                            label=f"{run_label(r.meta)}: {suffix}")
    for ax, (_, _, xlabel) in zip(axes, panels):
        ax.set_xlabel(xlabel, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[::2]:
        ax.set_ylabel("P(a^p = 1 | s)  /  request rate (log)")
    # log scale: a learned request head sits at a few percent, an untrained one (fixed-N) near 1/2
    axes[0].set_yscale("log")
    axes[0].set_ylim(FLOOR * 0.9, 1.05)
    axes[0].legend(fontsize=7)
    what = f"Request probability by plan age, staleness and obstacle distance (bins with ≥ {MIN_BIN} steps)"
    head_and_fit(fig, title(records, what), 9)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_request_timing(records: Sequence[Behaviour], path: str) -> None:
    """Histograms, per episode: steps between consecutive requests, and plan age at request."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    cmap = plt.get_cmap("tab10")
    for i, r in enumerate(records):
        n_ep = max(int(r.meta.get("episodes") or len(r.episodes["episode"])), 1)
        req = r.steps["request"].astype(bool)
        for ax, values in ((axes[0], request_intervals(r)), (axes[1], r.steps["plan_age"][req])):
            if values.size == 0:
                ax.plot([], [], color=cmap(i % 10), label=f"{run_label(r.meta)}: no requests")
                continue
            top = max(int(values.max()), 1)
            edges = np.arange(0, top + 3, max(1, (top + 2) // 60))
            ax.hist(values, bins=edges, weights=np.full(values.size, 1.0 / n_ep), histtype="step", lw=1.5,
                    color=cmap(i % 10), label=f"{run_label(r.meta)} ({values.size / n_ep:.1f} / episode)")
    axes[0].set_xlabel("steps between consecutive requests (same episode)")
    axes[1].set_xlabel("plan age at request (steps; since reset before the first plan)")
    for ax in axes:
        ax.set_ylabel("per episode")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    head_and_fit(fig, title(records, "When requests are made"), 9)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def pick_episodes(records: Behaviour, n: int = 3) -> list[int]:
    """Up to ``n`` episodes, one of each outcome first (success, collision, time-out), then more."""
    ep = records.episodes
    chosen = []
    for outcome in OUTCOMES:
        ids = ep["episode"][ep["outcome"] == outcome]
        if ids.size and len(chosen) < n:
            chosen.append(int(ids[0]))
    for e in ep["episode"]:
        if len(chosen) >= n:
            break
        if int(e) not in chosen:
            chosen.append(int(e))
    return chosen


def plot_timelines(records: Behaviour, path: str, n: int = 3) -> None:
    """A few episodes side by side, t on the x axis; rows: requests (ticks; red: discarding) with
    P(request), w, plan age, nearest obstacle distance; the outcome marked at the last step."""
    plt = _pyplot()
    episodes = pick_episodes(records, n)
    rows = ("request", "wait", "plan_age", "obstacle_distance")
    fig, axes = plt.subplots(len(rows), max(len(episodes), 1), figsize=(4.6 * max(len(episodes), 1), 7),
                             sharex="col", squeeze=False)
    s = records.steps
    for col, e in enumerate(episodes):
        sel = s["episode"] == e
        t = s["t"][sel]
        outcome = str(records.episodes["outcome"][e])
        colour = OUTCOME_COLOURS[outcome]
        ax = axes[0, col]
        ax.plot(t, s["p_request"][sel], color="tab:blue", lw=1, label="P(request)")
        req, disc = s["request"][sel].astype(bool), s["discard"][sel].astype(bool)
        ax.vlines(t[req & ~disc], 0, 1, color="black", lw=0.8, label="request")
        ax.vlines(t[disc], 0, 1, color="tab:red", lw=0.8, label="request discarding one in flight")
        dl = s["deliver"][sel].astype(bool)
        ax.plot(t[dl], np.full(dl.sum(), 1.05), "v", color="tab:green", ms=4, label="plan arrives")
        ax.set_ylim(0, 1.15)
        ax.set_title(f"episode {e}: {outcome} at t={t[-1] + 1}", color=colour, fontsize=9)
        axes[1, col].plot(t, s["wait"][sel], color="tab:purple", lw=1)
        axes[2, col].plot(t, s["plan_age"][sel], color="tab:brown", lw=1)
        axes[3, col].plot(t, s["obstacle_distance"][sel], color="tab:gray", lw=1)
        for row in range(len(rows)):
            axes[row, col].axvline(t[-1] + 1, color=colour, lw=2, alpha=0.7)
            axes[row, col].grid(alpha=0.3)
        axes[-1, col].set_xlabel("t (steps)")
    for row, name in enumerate(("request / P(request)", "w (wait)", "plan age", "nearest obstacle\n(centre distance)")):
        axes[row, 0].set_ylabel(name, fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    head_and_fit(fig, title([records], "Episode timelines (vertical band: the outcome at the last step)"), 9,
                 legend=(handles, labels, 7) if handles else None)
    fig.savefig(path, dpi=70)
    plt.close(fig)


def plot_timeout_map(records: Sequence[Behaviour], walls: Sequence[np.ndarray], path: str, last: int = 50) -> None:
    """Where time-out episodes spend their last ``last`` steps, over the map: a 2D histogram of the
    agent's position per run (log colour; a stalled agent is a hot spot), walls in grey.

    Args:
        walls: per record, the world's [H_cells, W_cells] bool wall grid (``records.wall_grid``).
    """
    plt = _pyplot()
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(1, len(records), figsize=(max(4.6 * len(records), 6.5), 5.2), squeeze=False)
    for ax, r, wall in zip(axes[0], records, walls):
        h, w = wall.shape[0] * CELL, wall.shape[1] * CELL
        ax.imshow(np.where(wall, 0.55, 1.0), cmap="gray", vmin=0, vmax=1, extent=(0, w, h, 0), interpolation="nearest")
        sel = last_steps(r, "timeout", last)
        n_timeouts = int(np.sum(r.episodes["outcome"] == "timeout"))
        if sel.any():
            # 4-unit bins (the agent's size), so a stalled agent fills a visible square
            counts, _, _ = np.histogram2d(r.steps["agent_y"][sel], r.steps["agent_x"][sel], bins=(h // 4, w // 4),
                                          range=((0, h), (0, w)))
            counts = np.where(counts > 0, counts, np.nan)
            im = ax.imshow(counts, cmap="inferno_r", norm=LogNorm(vmin=1, vmax=max(np.nanmax(counts), 2)),
                           extent=(0, w, h, 0), interpolation="nearest", alpha=0.9)
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label=f"steps (of {int(sel.sum())})")
            end = sel & (r.steps["t"] == r.episodes["length"][r.steps["episode"]] - 1)
            ax.plot(r.steps["agent_x"][end], r.steps["agent_y"][end], "x", color="tab:blue", ms=4, mew=1,
                    label="position at the time-out")
            ax.legend(fontsize=7, loc="lower left")
        else:
            ax.text(w / 2, h / 2, f"no time-outs in\n{len(r.episodes['episode'])} episodes", ha="center", va="center")
        ax.set_title(f"{run_label(r.meta)}: {n_timeouts} time-outs", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    head_and_fit(fig, title(records, f"Time-out episodes: agent position in their last {last} steps"), 9)
    fig.savefig(path, dpi=70)
    plt.close(fig)
