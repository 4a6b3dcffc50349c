"""The whole reward grid on one page (README.md, "The grid"): every cell, every method, the means
over seeds 0-2 and each cell's paired difference from today's reward before the refund (the cell
r^p = 0.01, refund 0: Warehouse-v1).

    python docs/results/rewards/grid.py [RUNS_CSV]      # default docs/results/runs.csv; prints Markdown

A cell is a configuration of the results table: refund 1.0 is Warehouse-v2, refund 0 Warehouse-v1,
and r^p is the ``plan_cost`` among its options (none: 0.01). Means are over the seeds named, with
their 95 % Student-t half-width; differences are paired by seed with the first cell, over the seeds
both have, as ``rtmr compare`` computes them.
"""

from __future__ import annotations

import sys
from pathlib import Path

from rtmr.core.validation import ConfigError
from rtmr.eval.stats import mean_ci
from rtmr.results.report import COMPARED, crossed_machines, decimals, markdown, pair
from rtmr.results.select import Selection, earliest, load

METHODS = ("full", "fixed-clock-20", "freeze")
SEEDS = (0, 1, 2)
DIFFERENCES = ("success_rate", "plans_per_episode")
SCALE = {key: scale for key, _, scale in COMPARED}
#: (r^p, refund) -> (environment, options) of the results table; the first is the base.
CELLS = {
    ("0.01", "0.0"): ("Warehouse-v1", "{}"),
    ("0.01", "1.0"): ("Warehouse-v2", "{}"),
    ("0.05", "1.0"): ("Warehouse-v2", '{"plan_cost": 0.05}'),
    ("0.1", "1.0"): ("Warehouse-v2", '{"plan_cost": 0.1}'),
    ("0.05", "0.0"): ("Warehouse-v1", '{"plan_cost": 0.05}'),
    ("0.1", "0.0"): ("Warehouse-v1", '{"plan_cost": 0.1}'),
}


def read_cells(path: str) -> dict[tuple[str, str], dict[str, dict[int, dict]]]:
    """{cell: {method: {seed: row}}} of the grid's methods and seeds at the medium preset."""
    df = earliest(load([path]))  # one row per run: the first published, where a run was repeated elsewhere
    out = {}
    for cell, (env, options) in CELLS.items():
        rows = Selection.parse(env, options, "medium", ",".join(METHODS), ("0-2",), "20", 2048).apply(df)
        out[cell] = {m: {int(r["seed"]): r for r in rows[rows["method"] == m].to_dict("records")} for m in METHODS}
    return out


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


def grid(path: str) -> str:
    cells = read_cells(path)
    base_cell = next(iter(CELLS))
    base_label = " ".join(base_cell)
    header = ["r^p", "refund", "method", "seeds", *(title for _, title, _ in COMPARED),
              f"success − ({base_label})", f"plans − ({base_label})", "machines differ (seeds)"]
    lines = []
    for cell, runs in cells.items():
        for method in METHODS:
            seeds = sorted(runs[method])
            if not seeds:
                lines.append([*cell, method, "not run", *[""] * 7])
                continue
            cols = [mean_cell(m, [runs[method][s][m] for s in seeds]) for m, _, _ in COMPARED]
            diffs = [difference_cell(cells[base_cell][method], runs[method], m) if cell != base_cell else ""
                     for m in DIFFERENCES]
            crossed = crossed_machines(cells[base_cell][method], runs[method]) if cell != base_cell else []
            lines.append([*cell, method, ",".join(map(str, seeds)), *cols, *diffs, ",".join(map(str, crossed))])
    footer = (f"Means ± 95 % Student-t half-width over the seeds named; differences paired by seed with the"
              f" cell ({base_label}) over the seeds both have, **bold** where the interval leaves out 0; the last"
              " column names the pairs whose two runs were measured on different machines (the machine is then"
              " confounded with the cell)."
              " Deterministic policy, 2048 evaluation episodes per seed, δ = 20. Rows: `" + path + "`.")
    return markdown(header, lines, [True, True] + [False] * 9, footer=footer)


if __name__ == "__main__":
    try:
        print(grid(sys.argv[1] if len(sys.argv) > 1 else str(Path("docs/results/runs.csv"))), end="")
    except ConfigError as err:
        sys.exit(f"grid.py: {err}")
