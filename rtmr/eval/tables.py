"""Tables 1 and 2 in the paper's layout, as Markdown and CSV, with the paper's numbers beside ours."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence

from rtmr.eval.paper import PAPER_TABLES
from rtmr.eval.stats import Estimate, mean_ci
from rtmr.train.methods import method_label, method_order

#: (key in a per-seed evaluation summary, column title, scale, unit)
COLUMNS = (
    ("success_rate", "Success Rate ↑", 100.0, "%"),
    ("collision_rate", "Collision Rate ↓", 100.0, "%"),
    ("plans_per_episode", "Plans/Ep. ↓", 1.0, ""),
)
ENV_TITLES = {"warehouse": "Warehouse", "evade": "Evade"}
#: The last sentence of every table's footer: what the paper's columns are over.
PAPER_COLUMNS_NOTE = "Paper columns: 20 seeds, 2048 episodes, 5×10^7 training steps."


def aggregate(per_seed: Sequence[Mapping[str, float]]) -> dict[str, Estimate]:
    """Per-seed summaries -> {column key: Estimate over seeds}."""
    return {key: mean_ci([s[key] for s in per_seed]) for key, *_ in COLUMNS}


def _fmt(e: Estimate, scale: float, unit: str) -> str:
    digits = 2
    if math.isnan(e.half_width):
        return f"{e.mean * scale:.{digits}f}{unit}"
    return f"{e.mean * scale:.{digits}f} ± {e.half_width * scale:.{digits}f}{unit}"


def _paper_cells(env: str, method: str) -> list[str]:
    row = PAPER_TABLES.get(env, {}).get(method)
    if row is None:
        return ["–"] * len(COLUMNS)
    units = [unit for *_, unit in COLUMNS]
    return [f"{row[2 * i]:.2f} ± {row[2 * i + 1]:.2f}{units[i]}" for i in range(len(COLUMNS))]


def markdown_table(env: str, results: Mapping[str, Sequence[Mapping[str, float]]], footer: str = "") -> str:
    """One table: rows are methods, our three metrics then the paper's three.

    Args:
        env: "warehouse" or "evade" (selects the paper's numbers).
        results: method -> per-seed summaries with the keys of ``COLUMNS``.
        footer: text placed under the table (preset, seeds, episodes, machine).
    """
    titles = [title for _, title, *_ in COLUMNS]
    header = ["Experiment", *titles, *(f"Paper: {t}" for t in titles)]
    lines = [
        f"### {ENV_TITLES.get(env, env)}",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|",
    ]
    for method in method_order(list(results)):
        est = aggregate(results[method])
        ours = [_fmt(est[key], scale, unit) for key, _, scale, unit in COLUMNS]
        label = method_label(method)
        lines.append("| " + " | ".join([label, *ours, *_paper_cells(env, method)]) + " |")
    if footer:
        lines += ["", footer]
    return "\n".join(lines) + "\n"


def csv_table(env: str, results: Mapping[str, Sequence[Mapping[str, float]]]) -> str:
    """The same table as CSV with separate mean / half-width / n columns."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    head = ["env", "method", "seeds"]
    for key, *_ in COLUMNS:
        head += [f"{key}_mean", f"{key}_ci95"]
    for key, *_ in COLUMNS:
        head += [f"paper_{key}_mean", f"paper_{key}_ci95"]
    writer.writerow(head)
    for method in method_order(list(results)):
        est = aggregate(results[method])
        row: list[object] = [env, method, est[COLUMNS[0][0]].n]
        for key, _, scale, _ in COLUMNS:
            row += [f"{est[key].mean * scale:.4f}", "" if math.isnan(est[key].half_width) else f"{est[key].half_width * scale:.4f}"]
        paper = PAPER_TABLES.get(env, {}).get(method)
        row += [f"{v:.2f}" for v in paper] if paper else [""] * (2 * len(COLUMNS))
        writer.writerow(row)
    return out.getvalue()


#: The per-run columns of ``runs_csv``: every number of a run's evaluation summary.
RUN_COLUMNS = ("success_rate", "collision_rate", "timeout_rate", "plans_per_episode", "plans_delivered_per_episode",
               "plans_discarded_per_episode", "mean_length", "episodes")


def runs_csv(env: str, results: Mapping[str, Sequence[Mapping[str, float]]], delay: str, deterministic: bool) -> str:
    """One row per (method, seed): the numbers the table aggregates, for checking it by hand and for
    ``rtmr compare`` (which reads such a file like a reproduction's folder). The last two columns
    say which evaluation the numbers are: its δ and whether the policy was deterministic (files
    written before 2026-12-15 lack them)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["env", "method", "seed", *RUN_COLUMNS, "delay", "deterministic"])
    for method in method_order(list(results)):
        for summary in sorted(results[method], key=lambda s: s.get("seed", 0)):
            writer.writerow([env, method, summary.get("seed", ""),
                             *(f"{float(summary[k]):.6g}" if k in summary else "" for k in RUN_COLUMNS),
                             delay, _mode_cell(deterministic)])
    return out.getvalue()


def _mode_cell(deterministic: bool) -> str:
    """The ``deterministic`` column of a per-run table: ``true`` or ``false``."""
    return "true" if deterministic else "false"


def read_runs_csv(path: str | os.PathLike, env: str, method: str, delay: str, episodes: int,
                  deterministic: bool) -> dict[int, dict]:
    """{seed: summary} of ``method`` on ``env`` in a file written by ``runs_csv``: only rows
    evaluated over ``episodes`` episodes, and, where the file records them, at δ = ``delay`` in the
    given mode. A file without those two columns (older reproductions) holds a reproduction's
    final evaluation, which is the deterministic one at the preset's δ; it is taken as such.

    Raises:
        ConfigError: the file is not such a table, or names a seed twice.
    """
    from rtmr.core.validation import ConfigError

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = {"env", "method", "seed", *RUN_COLUMNS} - set(rows[0] if rows else {})
    if missing:
        raise ConfigError(f"{os.fspath(path)!r} is not allowed: it is not a per-run table written by rtmr reproduce "
                          f"(no {', '.join(sorted(missing))} column)")
    out: dict[int, dict] = {}
    mode = _mode_cell(deterministic)
    for row in rows:
        if (row["env"], row["method"]) != (env, method) or int(float(row["episodes"])) != episodes:
            continue
        if row.get("delay", delay) != delay or row.get("deterministic", mode) != mode:
            continue
        seed = int(row["seed"])
        if seed in out:
            raise ConfigError(f"{os.fspath(path)!r} is not allowed: it names {env} {method} seed {seed} twice")
        out[seed] = {k: float(row[k]) for k in RUN_COLUMNS if row.get(k, "") != ""}
    return out


def metric_panels(env: str, results: Mapping[str, Sequence[Mapping[str, float]]]) -> tuple[list[str], list[dict]]:
    """What ``rtmr.viz.plots.plot_metrics`` draws for one table: the methods in row order and, per
    column, our means and 95% half-widths over seeds (scaled; None for a method with one seed,
    which has no interval) and the paper's (None where absent)."""
    methods = method_order(list(results))
    panels = []
    for col, (key, title, scale, unit) in enumerate(COLUMNS):
        est = [aggregate(results[m])[key] for m in methods]
        paper = [PAPER_TABLES.get(env, {}).get(m) for m in methods]
        panels.append({
            "title": title,
            "unit": unit,
            "means": [e.mean * scale for e in est],
            "half_widths": [None if math.isnan(e.half_width) else e.half_width * scale for e in est],
            "paper_means": [p[2 * col] if p else None for p in paper],
            "paper_half_widths": [p[2 * col + 1] if p else None for p in paper],
        })
    return methods, panels
