"""Reports from results rows: Tables 1 and 2 in the paper's layout, and paired comparisons.

Everything here is computed from a results table (``rtmr.results.table``) with pandas and written
by one Markdown writer, ``markdown``. Every number is rounded once, from the raw values, when it is
written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rtmr.core.validation import ConfigError
from rtmr.eval.stats import Estimate, mean_ci
from rtmr.results.paper import PAPER_TABLES
from rtmr.train.methods import method_label, method_order, parse_method

if TYPE_CHECKING:
    import pandas as pd

#: The paper's columns: (row key, column title, scale, unit).
COLUMNS = (
    ("success_rate", "Success Rate ↑", 100.0, "%"),
    ("collision_rate", "Collision Rate ↓", 100.0, "%"),
    ("plans_per_episode", "Plans/Ep. ↓", 1.0, ""),
)
#: What a comparison compares: (row key, column title, scale).
COMPARED = (
    ("success_rate", "success %", 100.0),
    ("collision_rate", "collision %", 100.0),
    ("timeout_rate", "time-out %", 100.0),
    ("plans_per_episode", "plans / episode", 1.0),
)
PAPER_COLUMNS_NOTE = "Paper columns: 20 seeds, 2048 episodes, 5×10^7 training steps."


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]], numeric: Sequence[bool] | None = None,
             title: str = "", intro: str = "", footer: str = "") -> str:
    """The one Markdown writer: an optional ``### title``, an intro paragraph, a pipe table
    (``numeric`` columns right-aligned) and a footer paragraph."""
    numeric = numeric or [False] * len(header)
    lines = [f"### {title}", ""] if title else []
    if intro:
        lines += [intro, ""]
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join("---:" if n else "---" for n in numeric) + "|")
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    if footer:
        lines += ["", footer]
    return "\n".join(lines) + "\n"


def family_title(env: str) -> str:
    """``Warehouse-v2`` -> ``Warehouse``: the paper's table an environment's results go beside."""
    from rtmr.registry import family

    return family(env)


def paper_row(env: str, method: str) -> tuple[float, ...] | None:
    """The paper's numbers for ``method`` on ``env``'s family (its Fixed Frequency (N) for every
    reading of fixed-N), or None."""
    table = PAPER_TABLES.get(family_title(env).lower(), {})
    try:
        m = parse_method(method)
    except ConfigError:
        return None
    key = f"fixed-clock-{m.interval}" if m.interval else str(m)
    return table.get(key)


def estimates(df: pd.DataFrame, keys: Sequence[str]) -> dict[str, dict[str, Estimate]]:
    """{method: {key: mean ± 95 % Student-t half-width over the method's seeds}}, methods in the
    paper's row order."""
    grouped = df.groupby("method")[list(keys)].agg(list)
    return {m: {k: mean_ci(grouped.loc[m, k]) for k in keys} for m in method_order(list(grouped.index))}


def _estimate_cell(e: Estimate, scale: float, unit: str) -> str:
    if math.isnan(e.half_width):
        return f"{e.mean * scale:.2f}{unit}"
    return f"{e.mean * scale:.2f} ± {e.half_width * scale:.2f}{unit}"


def paper_layout(df: pd.DataFrame, footer: str = "") -> str:
    """Table 1 (Warehouse) or 2 (Evade) for the rows of one configuration: our three metrics per
    method, then the paper's."""
    env = str(df["env"].iloc[0])
    titles = [title for _, title, *_ in COLUMNS]
    header = ["Experiment", *titles, *(f"Paper: {t}" for t in titles)]
    rows = []
    for method, est in estimates(df, [k for k, *_ in COLUMNS]).items():
        paper = paper_row(env, method)
        ours = [_estimate_cell(est[key], scale, unit) for key, _, scale, unit in COLUMNS]
        theirs = ([f"{paper[2 * i]:.2f} ± {paper[2 * i + 1]:.2f}{unit}" for i, (*_, unit) in enumerate(COLUMNS)]
                  if paper else ["–"] * len(COLUMNS))
        rows.append([method_label(method), *ours, *theirs])
    return markdown(header, rows, [False] + [True] * (len(header) - 1), title=family_title(env), footer=footer)


def paper_layout_csv(df: pd.DataFrame) -> str:
    """The same table as CSV: mean and half-width columns (scaled, 4 decimals), the paper's beside."""
    import pandas as pd

    env = str(df["env"].iloc[0])
    out = []
    for method, est in estimates(df, [k for k, *_ in COLUMNS]).items():
        row = {"env": env, "method": method, "seeds": est[COLUMNS[0][0]].n}
        for key, _, scale, _ in COLUMNS:
            row[f"{key}_mean"] = f"{est[key].mean * scale:.4f}"
            row[f"{key}_ci95"] = "" if math.isnan(est[key].half_width) else f"{est[key].half_width * scale:.4f}"
        paper = paper_row(env, method)
        for i, (key, *_) in enumerate(COLUMNS):
            row[f"paper_{key}_mean"] = f"{paper[2 * i]:.2f}" if paper else ""
            row[f"paper_{key}_ci95"] = f"{paper[2 * i + 1]:.2f}" if paper else ""
        out.append(row)
    return pd.DataFrame(out).to_csv(index=False, lineterminator="\n")


def metric_panels(df: pd.DataFrame) -> tuple[list[str], list[dict]]:
    """What ``rtmr.viz.plots.plot_metrics`` draws for one table: the methods in row order and, per
    column, our means and 95% half-widths (scaled; None for a method with one seed) and the paper's."""
    env = str(df["env"].iloc[0])
    est = estimates(df, [k for k, *_ in COLUMNS])
    methods = list(est)
    panels = []
    for col, (key, title, scale, unit) in enumerate(COLUMNS):
        paper = [paper_row(env, m) for m in methods]
        panels.append({
            "title": title,
            "unit": unit,
            "means": [est[m][key].mean * scale for m in methods],
            "half_widths": [None if math.isnan(est[m][key].half_width) else est[m][key].half_width * scale
                            for m in methods],
            "paper_means": [p[2 * col] if p else None for p in paper],
            "paper_half_widths": [p[2 * col + 1] if p else None for p in paper],
        })
    return methods, panels


@dataclass(frozen=True)
class Paired:
    """One metric of one pair: ``base`` and ``other`` over the seeds both have, and other − base."""

    metric: str
    seeds: tuple[int, ...]
    base: float
    other: float
    difference: float
    half_width: float  # nan with one pair
    pairs: int = 0  # how many values the interval is over: seeds, or (seed, episode) pairs

    @property
    def beyond_noise(self) -> bool | None:
        """Whether the 95 % interval of the difference leaves out 0 (None: one seed, no interval)."""
        if math.isnan(self.half_width):
            return None
        return abs(self.difference) > self.half_width


def pair(base: dict[int, dict], other: dict[int, dict], metric: str, scale: float = 1.0) -> Paired | None:
    """``metric`` of the seeds in both ``base`` and ``other`` (None if they share none). Values
    that are lists (per-episode outcomes) are paired element by element within each seed."""
    seeds = sorted(set(base) & set(other))
    if not seeds:
        return None
    a, b = [], []
    for s in seeds:
        x, y = base[s][metric], other[s][metric]
        if isinstance(x, list):
            if len(x) != len(y):
                raise ConfigError(f"seed {s} is not allowed: its evaluations hold {len(x)} and {len(y)} episodes")
            a += x
            b += y
        else:
            a.append(x)
            b.append(y)
    a = [v * scale for v in a]
    b = [v * scale for v in b]
    diff = mean_ci([y - x for x, y in zip(a, b)])
    return Paired(metric, tuple(seeds), sum(a) / len(a), sum(b) / len(b), diff.mean, diff.half_width, len(a))


def decimals(scale: float) -> int:
    """Decimals a compared value is written with: one for rates in points (scale 100), else two."""
    return 1 if scale == 100.0 else 2


def paired_cell(p: Paired, scale: float) -> str:
    digits = decimals(scale)
    change = f"{round(p.difference, digits) + 0.0:+.{digits}f}"  # + 0.0: no "-0.0"
    if p.beyond_noise is None:
        return f"{p.base:.{digits}f} → {p.other:.{digits}f} ({change}, one seed; --by episode gives an interval)"
    mark = "**" if p.beyond_noise else ""
    return f"{p.base:.{digits}f} → {p.other:.{digits}f} ({mark}{change} ± {p.half_width:.{digits}f}{mark})"


def paired_columns(a: Sequence[float], b: Sequence[float], digits: int) -> list[str]:
    """Three cells for seeds paired in order: ``a``'s mean ± 95 % Student-t half-width, ``b``'s,
    and the mean of b − a ± its half-width, bold where beyond the noise."""
    ea, eb, ed = mean_ci(a), mean_ci(b), mean_ci([y - x for x, y in zip(a, b)])
    bold = "**" if abs(ed.mean) > ed.half_width else ""
    return [f"{ea.mean:.{digits}f} ± {ea.half_width:.{digits}f}", f"{eb.mean:.{digits}f} ± {eb.half_width:.{digits}f}",
            f"{bold}{ed.mean:+.{digits}f} ± {ed.half_width:.{digits}f}{bold}"]


def by_seed(df: pd.DataFrame) -> dict[str, dict[int, dict]]:
    """{method: {seed: row}} of rows of one configuration."""
    return {m: {int(r["seed"]): r for r in g.to_dict("records")} for m, g in df.groupby("method")}


def crossed_machines(base: dict[int, dict], other: dict[int, dict]) -> list[int]:
    """The paired seeds whose two rows were measured on different machines."""
    return [s for s in sorted(set(base) & set(other)) if base[s].get("machine") != other[s].get("machine")]


def comparison(rows: list[tuple[str, list[Paired], list[int]]], intro: str) -> str:
    """The comparison table: per method its seeds and one cell per compared metric; a column says
    which seeds pair rows of two machines, where any do (the machine is then confounded with the
    change)."""
    crossed = any(c for *_, c in rows)
    header = ["method", "seeds", *(title for _, title, _ in COMPARED)] + (["machines differ (seeds)"] if crossed else [])
    table = []
    for method, pairs, cross in rows:
        cells = [method_label(method), ",".join(str(s) for s in pairs[0].seeds)]
        cells += [paired_cell(p, scale) for p, (_, _, scale) in zip(pairs, COMPARED)]
        if crossed:
            cells.append(",".join(map(str, cross)) or "–")
        table.append(cells)
    return markdown(header, table, intro=intro)
