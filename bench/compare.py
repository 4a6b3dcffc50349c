"""Training throughput of this tree against another commit, side by side in one run; prints JSON.

Absolute steps/s drift on a shared machine by tens of percent from one hour to the next, so a
speed-up is only measured against its baseline run alternately on the same machine: this script
exports ``REV`` with ``git archive`` into a temporary folder and runs ``bench/train_throughput.py``
of each tree (with that tree's ``rtmr`` first on ``PYTHONPATH``) ``--runs`` times, alternating,
then reports every run, the medians and the ratios of the medians (this tree / REV).

Usage:
    python bench/compare.py --rev 520274c -- --env warehouse
    python bench/compare.py --rev HEAD~3 --runs 3 -- --env warehouse --repeats 2
    python bench/compare.py --rev eb5e135 --this-extra "--update-chunk 16" -- --env warehouse
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

KEYS = (
    "iteration_steps_per_s",
    "iteration_steps_per_s_one_plan_per_episode",
    "rollout_steps_per_s",
    "rollout_steps_per_s_one_plan_per_episode",
    "update_steps_per_s",
)
ROOT = Path(__file__).resolve().parent.parent


def export(rev: str, where: Path) -> str:
    """Write the tree of ``rev`` under ``where``; return its full commit hash."""
    commit = subprocess.run(["git", "rev-parse", rev], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()
    archive = subprocess.run(["git", "archive", commit], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(where)], input=archive, check=True)
    return commit


def run(tree: Path, args: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    where = subprocess.run([sys.executable, "-c", "import rtmr; print(rtmr.__file__)"], env=env, cwd=tree,
                           check=True, capture_output=True, text=True).stdout.strip()
    if not Path(where).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"{tree}: python imports rtmr from {where}, not from this tree")
    out = subprocess.run([sys.executable, str(tree / "bench" / "train_throughput.py"), *args], env=env, cwd=tree,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rev", required=True, help="the baseline commit")
    parser.add_argument("--runs", type=int, default=3, help="alternating runs of each tree")
    parser.add_argument("--this-extra", default="", help="further arguments for this tree's run only, e.g. "
                        "'--update-chunk 16' (an option the baseline does not have)")
    parser.add_argument("bench_args", nargs="*", help="arguments for bench/train_throughput.py (after --)")
    args = parser.parse_args()
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip())
    with tempfile.TemporaryDirectory(prefix="rtmr-compare-") as tmp:
        base_tree = Path(tmp)
        base_commit = export(args.rev, base_tree)
        runs: dict[str, list[dict]] = {"base": [], "this": []}
        for i in range(args.runs):
            for name, tree in (("base", base_tree), ("this", ROOT)):
                print(f"run {i + 1}/{args.runs}: {name}", file=sys.stderr, flush=True)
                extra = args.this_extra.split() if name == "this" else []
                result = run(tree, [*args.bench_args, *extra])
                runs[name].append({k: result.get(k) for k in KEYS})
    medians = {name: {k: statistics.median(r[k] for r in rows) for k in KEYS} for name, rows in runs.items()}
    print(json.dumps({
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "base": base_commit,
        "this": head + (" (with uncommitted changes)" if dirty else ""),
        "bench_args": args.bench_args,
        "this_extra": args.this_extra,
        "runs": runs,
        "median": medians,
        "ratio_this_over_base": {k: medians["this"][k] / medians["base"][k] for k in KEYS},
    }, indent=2))


if __name__ == "__main__":
    main()
