"""Rule 2 of the reward grid (README.md, "Rule 2, spelled out"): the r^p whose Freeze plans per
episode at refund 1.0 (Warehouse-v2) is closest to the paper's Warehouse Freeze (2.69), a tie
keeping the smaller.

    python docs/results/rewards/rule2.py [RUNS_CSV]     # default docs/results/runs.csv; prints Markdown
"""

from __future__ import annotations

import sys

import numpy as np

from rtmr.core.validation import ConfigError
from rtmr.eval.stats import mean_ci
from rtmr.results.report import markdown
from rtmr.results.select import Selection, earliest, load

PAPER_FREEZE_PLANS = 2.69
SEEDS = (0, 1, 2)
PLAN_COSTS = {0.01: "{}", 0.05: '{"plan_cost": 0.05}', 0.1: '{"plan_cost": 0.1}'}


def freeze_plans(path: str) -> dict[float, dict[int, float]]:
    df = earliest(load([path]))  # one row per run: the first published, where a run was repeated elsewhere
    out = {}
    for rp, options in PLAN_COSTS.items():
        rows = Selection.parse("Warehouse-v2", options, "medium", "freeze", ("0-2",), "20", 2048).apply(df)
        plans = dict(zip(rows["seed"], rows["plans_per_episode"]))
        missing = [s for s in SEEDS if s not in plans]
        if missing:
            raise ConfigError(f"{path}: Freeze seeds {missing} at r^p = {rp:g} missing; rule 2 needs seeds {list(SEEDS)}")
        out[rp] = plans
    return out


def rule2(path: str) -> str:
    cells = freeze_plans(path)
    distance = {rp: np.array([abs(plans[s] - PAPER_FREEZE_PLANS) for s in SEEDS]) for rp, plans in cells.items()}
    rows = []
    for rp, plans in cells.items():
        values = [plans[s] for s in SEEDS]
        rows.append([f"{rp:g}", ", ".join(f"{v:.2f}" for v in values), f"{np.mean(values):.2f}",
                     f"{distance[rp].mean():.2f}"])
    text = markdown(["r^p", "Freeze plans / episode, seeds 0-2", "mean", "mean distance to 2.69"], rows,
                    [True, False, True, True])
    candidate = min(distance, key=lambda rp: (distance[rp].mean(), rp))
    chosen = candidate
    text += "\n"
    for rp in sorted(r for r in distance if r < candidate):
        diff = mean_ci(distance[rp] - distance[candidate])  # paired over the seeds, as rtmr compare
        tied = diff.mean - diff.half_width <= 0
        text += (f"r^p {rp:g} against the closest, {candidate:g}: distance difference {diff.mean:+.2f} ± "
                 f"{diff.half_width:.2f} ({'a tie' if tied else 'beyond the noise'})\n")
        if tied:
            chosen = rp
            break
    return text + f"\nclosest: r^p = {candidate:g}; chosen by rule 2: **r^p = {chosen:g}**\n"


if __name__ == "__main__":
    try:
        print(rule2(sys.argv[1] if len(sys.argv) > 1 else "docs/results/runs.csv"), end="")
    except ConfigError as err:
        sys.exit(f"rule2.py: {err}")
