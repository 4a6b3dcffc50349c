"""The whole reward grid on one page (README.md, "The grid"): every cell, every method, the means
over seeds 0-2 and each cell's paired difference from the first cell given.

    python docs/results/rewards/grid.py \\
        "0.01 0.0=docs/results/medium/v1-seeds0-4/warehouse/runs.csv" \\
        "0.01 1.0=docs/results/rewards/rp0.01-refund1.0/runs.csv+docs/results/medium/v2/runs.csv" \\
        "0.05 1.0=docs/results/rewards/rp0.05-refund1.0/runs.csv" ...

Each argument is ``"R^P REFUND=CSV[+CSV...]"``: a cell's r^p and collision refund, then the
``runs.csv`` tables (as ``rtmr reproduce`` writes them) that hold its runs. Only the grid's methods
and seeds are read from them, joined as ``rtmr compare --include`` joins them (a seed that two
tables give different numbers for is refused). The first cell is the one every other is compared
with, paired by seed (95 % Student-t half-width over the seeds both have, as ``rtmr compare``
computes it). Prints Markdown.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rtmr.core.validation import ConfigError
from rtmr.eval.compare import METRICS, decimals, merged, pair
from rtmr.eval.stats import mean_ci

METHODS = ("full", "fixed-clock-20", "freeze")
SEEDS = (0, 1, 2)
DIFFERENCES = ("success_rate", "plans_per_episode")
SCALE = {key: scale for key, _, scale in METRICS}


def read_cell(spec: str) -> tuple[str, dict[str, dict[int, dict]]]:
    """``"R^P REFUND=a.csv+b.csv"`` → (label, {method: {seed: summary}}), the tables joined as
    ``rtmr compare --include`` joins them."""
    label, sep, paths = spec.partition("=")
    if not sep or len(label.split()) != 2:
        sys.exit(f"{spec!r}: expected \"R^P REFUND=CSV[+CSV...]\", e.g. \"0.05 1.0=runs.csv\"")
    sources = [Path(p) for p in paths.split("+")]
    for source in sources:
        if not source.is_file():
            sys.exit(f"{source}: no such table (cell {label})")
    try:
        runs = {m: merged(sources, "warehouse", m, "20", 2048, True) for m in METHODS}
    except ConfigError as e:
        sys.exit(f"cell {label}: {e}")
    return label, {m: {s: v for s, v in seeds.items() if s in SEEDS} for m, seeds in runs.items()}


def mean_cell(metric: str, values: list[float]) -> str:
    """Mean ± 95 % half-width, in points for rates; the mean alone for one value."""
    est = mean_ci([SCALE[metric] * v for v in values])
    d = decimals(SCALE[metric])
    return f"{est.mean:.{d}f}" if est.n < 2 else f"{est.mean:.{d}f} ± {est.half_width:.{d}f}"


def difference_cell(base: dict[int, dict], runs: dict[int, dict], metric: str) -> str:
    """runs − base paired by seed, **bold** beyond the noise; empty with fewer than two pairs."""
    p = pair(base, runs, metric, SCALE[metric])
    if p is None or len(p.seeds) < 2:
        return ""
    d = decimals(SCALE[metric])
    text = f"{p.difference:+.{d}f} ± {p.half_width:.{d}f}"
    return f"**{text}**" if p.beyond_noise else text


def main(specs: list[str]) -> None:
    cells = [read_cell(s) for s in specs]
    base_label, base = cells[0]
    print("| r^p | refund | method | seeds | success % | collision % | time-out % | plans / episode |"
          f" success − ({base_label}) | plans − ({base_label}) |")
    print("|---:|---:|---|---|---|---|---|---|---|---|")
    for label, runs in cells:
        rp, refund = label.split()
        for method in METHODS:
            seeds = sorted(runs[method])
            if not seeds:
                print(f"| {rp} | {refund} | {method} | not run | | | | | | |")
                continue
            cols = [mean_cell(m, [runs[method][s][m] for s in seeds]) for m, _, _ in METRICS]
            diffs = [difference_cell(base[method], runs[method], m) if label != base_label else ""
                     for m in DIFFERENCES]
            print(f"| {rp} | {refund} | {method} | {','.join(map(str, seeds))} | " + " | ".join(cols + diffs) + " |")
    print(f"\nMeans ± 95 % Student-t half-width over the seeds named; differences paired by seed with the"
          f" cell ({base_label}) over the seeds both have, **bold** where the interval leaves out 0."
          " Deterministic policy, 2048 evaluation episodes per seed, δ = 20.")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
