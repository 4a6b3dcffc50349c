"""Builds docs/results/runs.csv from the per-folder tables published before 2026-12-20.

Until then every study kept its own ``runs.csv`` whose rows did not say which environment version,
settings, preset or machine made them (``env`` was ``warehouse``; the rest was in the folder's
README). This script reads each of those files as it stood at commit ``LEGACY`` (the last one before
the migration, so it gives the same table whenever it is run), gives its rows the configuration
that the folder's README and table footer state (``FILES``, checked file by file), and writes the
one results table. Rows that two files both hold (a join, a copy) are kept once; two that disagree
would be refused.

Provenance of a migrated row: ``date`` is the day of the commit that first published the row (git
blame at ``LEGACY``); ``machine`` follows from it: the project ran on an Intel CPU of the Sapphire
Rapids class until 2026-12-16 and on a 2-core AMD EPYC from 2026-12-17 (``docs/results/README.md``).
A session never outlives its day's machine, so a row is published on the machine that ran it.

The legacy files wrote each metric to 6 significant digits. Every metric is a mean over the
evaluation's episodes of whole counts (successes, plans, steps), so its value is k / episodes; a
written value within a quarter step of such a k is given back as k / episodes exactly
(``rtmr.results.table.exact``), which is what the published tables were computed from.

    python docs/results/migration/build_runs_table.py    # writes docs/results/runs.csv
"""

from __future__ import annotations

import csv
import datetime
import io
import subprocess
import sys
from pathlib import Path

LEGACY = "19365d8"
ROOT = Path(__file__).resolve().parents[3]
INTEL = "Intel (Sapphire Rapids class), 2 cores"
AMD = "AMD EPYC, 2 cores"
FIRST_AMD_DAY = datetime.date(2026, 12, 17)

MEDIUM = dict(preset="medium", delay="20", deterministic=True, episodes=2048)
QUICK = dict(preset="quick", delay="20", deterministic=False, episodes=512)
FLOOR = {"robot_routes": "floor"}
#: Every per-run file published at LEGACY -> (registered environment, settings beyond it, evaluation).
#: A run trained as an older version plus settings that make a newer one is recorded as the newer
#: (Warehouse-v1 with collision_refund=1.0 is Warehouse-v2); r^p is ``plan_cost`` when not 0.01.
FILES = {
    "quick/warehouse/runs.csv": ("Warehouse-v0", {}, QUICK),
    "quick/evade/runs.csv": ("Evade-v0", {}, QUICK),
    "medium/warehouse/runs.csv": ("Warehouse-v0", {}, MEDIUM),
    "medium/evade/runs.csv": ("Evade-v0", {}, MEDIUM),
    "medium/v1/runs.csv": ("Warehouse-v1", {}, MEDIUM),
    "medium/v1/runs_freeze_avoid.csv": ("Warehouse-v1", {}, MEDIUM),
    "medium/v1-seeds0-4/warehouse/runs.csv": ("Warehouse-v1", {}, MEDIUM),
    "medium/channel-ab/ahead_runs.csv": ("Warehouse-v1", {}, MEDIUM),
    "medium/channel-ab/line_runs.csv": ("Warehouse-v0", {}, MEDIUM),
    "medium/channel-ab/line/warehouse/runs.csv": ("Warehouse-v0", {}, MEDIUM),
    "medium/v2/runs.csv": ("Warehouse-v2", {}, MEDIUM),
    "medium/v2-joined/warehouse/runs.csv": ("Warehouse-v2", {}, MEDIUM),
    "medium/v2/evade_runs.csv": ("Evade-v2", {}, MEDIUM),
    "medium/v2-joined/evade/runs.csv": ("Evade-v2", {}, MEDIUM),
    "paper-1seed/runs.csv": ("Warehouse-v1", {}, dict(MEDIUM, preset="paper")),
    "rewards/rp0.01-refund1.0/runs.csv": ("Warehouse-v2", {}, MEDIUM),
    "rewards/rp0.05-refund1.0/runs.csv": ("Warehouse-v2", {"plan_cost": 0.05}, MEDIUM),
    "rewards/rp0.1-refund1.0/runs.csv": ("Warehouse-v2", {"plan_cost": 0.1}, MEDIUM),
    "rewards/rp0.05-refund0.0/runs.csv": ("Warehouse-v1", {"plan_cost": 0.05}, MEDIUM),
    "rewards/rp0.1-refund0.0/runs.csv": ("Warehouse-v1", {"plan_cost": 0.1}, MEDIUM),
    "worlds/w1/runs.csv": ("Warehouse-v1", FLOOR, MEDIUM),
    "worlds/w2/runs.csv": ("Warehouse-v1", {**FLOOR, "view_size": 16}, MEDIUM),
    "worlds/w3/runs.csv": ("Warehouse-v1", {**FLOOR, "start_distance": 96}, MEDIUM),
    "worlds/w4/runs.csv": ("Warehouse-v1", {**FLOOR, "obstacle_clearance": 8}, MEDIUM),
    "worlds/w5/runs.csv": ("Warehouse-v1", {**FLOOR, "obstacle_clearance": 8, "view_size": 16}, MEDIUM),
    "worlds/w6/runs.csv": ("Warehouse-v1", {**FLOOR, "obstacle_clearance": 8, "start_distance": 96}, MEDIUM),
    "worlds/w7/runs.csv": ("Warehouse-v1", {**FLOOR, "obstacle_clearance": 8, "view_size": 16, "start_distance": 96},
                           MEDIUM),
    "worlds/e1/evade/runs.csv": ("Evade-v2", {"obstacle_clearance": 12}, MEDIUM),
    "worlds/e2/evade/runs.csv": ("Evade-v2", {"obstacle_clearance": 12, "view_size": 16}, MEDIUM),
}


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True, text=True).stdout


def line_dates(path: str) -> list[datetime.date]:
    """The day (UTC) each line of ``path`` at LEGACY was first committed."""
    dates, current = [], None
    for line in git("blame", "--line-porcelain", LEGACY, "--", path).splitlines():
        if line.startswith("committer-time "):
            current = datetime.datetime.fromtimestamp(int(line.split()[1]), datetime.UTC).date()
        elif line.startswith("\t"):
            dates.append(current)
    return dates


def legacy_rows() -> list[dict]:
    from rtmr import registry
    from rtmr.results import table

    rows = []
    for name, (env, options, evaluation) in FILES.items():
        path = f"docs/results/{name}"
        text = git("show", f"{LEGACY}:{path}")
        dates = line_dates(path)
        records = list(csv.DictReader(io.StringIO(text)))
        assert len(records) == len(dates) - 1, path
        # each file's settings are checked as the registry sees them: no option it does not know
        registry.make(env, **{k: v for k, v in options.items()})
        for record, date in zip(records, dates[1:]):
            assert record["env"] == env.split("-v")[0].lower(), (path, record["env"])
            if "delay" in record:
                assert record["delay"] == evaluation["delay"], path
                assert record["deterministic"] == ("true" if evaluation["deterministic"] else "false"), path
            assert int(float(record["episodes"])) == evaluation["episodes"], path
            row = {"env": env, "options": table.options_text(options), "preset": evaluation["preset"], "training": "{}",
                   "method": record["method"], "seed": int(record["seed"]), "delay": evaluation["delay"],
                   "episodes": evaluation["episodes"], "deterministic": evaluation["deterministic"],
                   "machine": INTEL if date < FIRST_AMD_DAY else AMD, "date": date.isoformat()}
            row.update({k: table.exact(float(record[k]), evaluation["episodes"]) for k in table.METRICS})
            rows.append(row)
    return rows


def main() -> None:
    from rtmr.results import table

    rows = legacy_rows()
    df = table.combine([table.frame(rows)], "the legacy files")
    out = ROOT / "docs" / "results" / table.FILE
    table.write(out, df)
    print(f"{len(rows)} legacy rows, {len(df)} distinct, written to {out.relative_to(ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    main()
