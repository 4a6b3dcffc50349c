"""Rule 2 of the reward grid (README.md, "Rule 2, spelled out"): the r^p whose Freeze plans per
episode at refund 1.0 is closest to the paper's Warehouse Freeze (2.69), a tie keeping the smaller.

    python docs/results/rewards/rule2.py results/rewards/rp0.01-refund1.0/warehouse/runs.csv \\
        results/rewards/rp0.05-refund1.0/warehouse/runs.csv results/rewards/rp0.1-refund1.0/warehouse/runs.csv

Each argument is one cell's ``runs.csv`` (``rtmr reproduce`` writes it; its folder name carries
r^p as ``rp<value>-``). Prints a Markdown table and the choice.
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np

from rtmr.eval.stats import mean_ci

PAPER_FREEZE_PLANS = 2.69
SEEDS = (0, 1, 2)


def freeze_plans(path: Path) -> dict[int, float]:
    with path.open() as f:
        rows = [r for r in csv.DictReader(f) if r["method"] == "freeze"]
    plans = {int(r["seed"]): float(r["plans_per_episode"]) for r in rows}
    missing = [s for s in SEEDS if s not in plans]
    if missing:
        sys.exit(f"{path}: Freeze seeds {missing} missing; rule 2 needs seeds {list(SEEDS)}")
    return plans


def plan_cost(path: Path) -> float:
    match = re.search(r"rp([0-9.]+)-", str(path))
    if match is None:
        sys.exit(f"{path}: no rp<value>- in the path to read r^p from")
    return float(match.group(1))


def main(paths: list[str]) -> None:
    cells = sorted((plan_cost(Path(p)), freeze_plans(Path(p))) for p in paths)
    distance = {rp: np.array([abs(plans[s] - PAPER_FREEZE_PLANS) for s in SEEDS]) for rp, plans in cells}
    print("| r^p | Freeze plans / episode, seeds 0-2 | mean | mean distance to 2.69 |")
    print("|---:|---|---:|---:|")
    for rp, plans in cells:
        values = [plans[s] for s in SEEDS]
        print(f"| {rp:g} | {', '.join(f'{v:.2f}' for v in values)} | {np.mean(values):.2f} | {distance[rp].mean():.2f} |")
    candidate = min(distance, key=lambda rp: (distance[rp].mean(), rp))
    chosen = candidate
    print()
    for rp in sorted(r for r in distance if r < candidate):
        diff = mean_ci(distance[rp] - distance[candidate])  # paired over the seeds, as rtmr compare
        tied = diff.mean - diff.half_width <= 0
        print(f"r^p {rp:g} against the closest, {candidate:g}: distance difference {diff.mean:+.2f} ± {diff.half_width:.2f}"
              f" ({'a tie' if tied else 'beyond the noise'})")
        if tied:
            chosen = rp
            break
    print(f"\nclosest: r^p = {candidate:g}; chosen by rule 2: **r^p = {chosen:g}**")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
