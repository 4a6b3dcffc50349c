"""The whole reward grid on one page (README.md, "The grid"): every cell, every method, the means
over seeds 0-2 and each cell's paired difference from the first cell given.

    python docs/results/rewards/grid.py \\
        "0.01 0.0=docs/results/medium/v1-seeds0-4/warehouse/runs.csv" \\
        "0.01 1.0=docs/results/rewards/rp0.01-refund1.0/runs.csv+docs/results/medium/v2/runs.csv" \\
        "0.05 1.0=docs/results/rewards/rp0.05-refund1.0/runs.csv" ...

Each argument is ``"R^P REFUND=CSV[+CSV...]"``: a cell's r^p and collision refund, then the
``runs.csv`` tables (as ``rtmr reproduce`` writes them) that hold its runs. Only the grid's methods
and seeds are read from them; a run given different numbers by two tables is refused. The first
cell is the one every other is compared with, paired by seed (95 % Student-t half-width over the
seeds both have, as ``rtmr compare`` computes it). Prints Markdown.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from rtmr.eval.stats import mean_ci

METHODS = ("full", "fixed-clock-20", "freeze")
SEEDS = (0, 1, 2)
METRICS = ("success_rate", "collision_rate", "timeout_rate", "plans_per_episode")
PERCENT = {"success_rate", "collision_rate", "timeout_rate"}


def read_cell(spec: str) -> tuple[str, dict[tuple[str, int], dict[str, float]]]:
    """``"R^P REFUND=a.csv+b.csv"`` → (label, {(method, seed): {metric: value}})."""
    label, sep, paths = spec.partition("=")
    if not sep or len(label.split()) != 2:
        sys.exit(f"{spec!r}: expected \"R^P REFUND=CSV[+CSV...]\", e.g. \"0.05 1.0=runs.csv\"")
    runs: dict[tuple[str, int], dict[str, float]] = {}
    for path in paths.split("+"):
        if not Path(path).is_file():
            sys.exit(f"{path}: no such table (cell {label})")
        with open(path) as f:
            for row in csv.DictReader(f):
                key = (row["method"], int(row["seed"]))
                if row["env"] != "warehouse" or key[0] not in METHODS or key[1] not in SEEDS:
                    continue
                if row["deterministic"] != "true" or row["delay"] != "20" or row["episodes"] != "2048":
                    continue
                values = {m: float(row[m]) for m in METRICS}
                if key in runs and runs[key] != values:
                    sys.exit(f"cell {label}: {key[0]} seed {key[1]} has different numbers in two tables")
                runs[key] = values
    return label, runs


def fmt(metric: str, values: list[float], signed: bool = False) -> str:
    """Mean ± 95 % half-width, in points for rates; the mean alone for one value."""
    scale = 100.0 if metric in PERCENT else 1.0
    est = mean_ci([scale * v for v in values])
    digits = 1 if metric in PERCENT else 2
    mean = f"{est.mean:+.{digits}f}" if signed else f"{est.mean:.{digits}f}"
    return mean if est.n < 2 else f"{mean} ± {est.half_width:.{digits}f}"


def main(specs: list[str]) -> None:
    cells = [read_cell(s) for s in specs]
    base_label, base = cells[0]
    print("| r^p | refund | method | seeds | success % | collision % | time-out % | plans / episode |"
          f" success − ({base_label}) | plans − ({base_label}) |")
    print("|---:|---:|---|---|---|---|---|---|---|---|")
    for label, runs in cells:
        rp, refund = label.split()
        for method in METHODS:
            seeds = [s for s in SEEDS if (method, s) in runs]
            if not seeds:
                print(f"| {rp} | {refund} | {method} | not run | | | | | | |")
                continue
            cols = [fmt(m, [runs[method, s][m] for s in seeds]) for m in METRICS]
            paired = [s for s in seeds if (method, s) in base]
            diffs = []
            for m in ("success_rate", "plans_per_episode"):
                if label == base_label or len(paired) < 2:
                    diffs.append("")
                    continue
                d = np.array([runs[method, s][m] - base[method, s][m] for s in paired])
                text = fmt(m, list(d), signed=True)
                beyond = abs(mean_ci(d).mean) > mean_ci(d).half_width
                diffs.append(f"**{text}**" if beyond else text)
            print(f"| {rp} | {refund} | {method} | {','.join(map(str, seeds))} | " + " | ".join(cols + diffs) + " |")
    print(f"\nMeans ± 95 % Student-t half-width over the seeds named; differences paired by seed with the"
          f" cell ({base_label}) over the seeds both have, **bold** where the interval leaves out 0."
          " Deterministic policy, 2048 evaluation episodes per seed, δ = 20.")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
