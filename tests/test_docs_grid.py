"""The reward grid's summary script (docs/results/rewards/grid.py) pairs cells by seed and refuses
tables that disagree, so the published grid says what its runs say."""

import csv
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
GRID = ROOT / "docs" / "results" / "rewards" / "grid.py"
FIELDS = ["env", "method", "seed", "success_rate", "collision_rate", "timeout_rate",
          "plans_per_episode", "plans_delivered_per_episode", "plans_discarded_per_episode",
          "mean_length", "episodes", "delay", "deterministic"]


def write_runs(path: pathlib.Path, rows: list[tuple[str, int, float, float]]) -> str:
    """rows: (method, seed, success rate, plans per episode)."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FIELDS)
        for method, seed, success, plans in rows:
            w.writerow(["warehouse", method, seed, success, 1 - success, 0, plans, plans, 0, 100,
                        2048, 20, "true"])
    return str(path)


def run_grid(*specs: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(GRID), *specs], capture_output=True, text=True, cwd=ROOT)


def row_of(out: str, rp: str, refund: str, method: str) -> list[str]:
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:3] == [rp, refund, method]:
            return cells
    raise AssertionError(f"no row {rp} {refund} {method} in\n{out}")


def test_paired_difference_and_missing_cell(tmp_path):
    base = write_runs(tmp_path / "base.csv", [("freeze", s, 0.90, 1.0) for s in range(3)]
                      + [("full", s, 0.90 + 0.01 * s, 2.0) for s in range(3)])
    # seeds 0-1 in one table, seed 2 in another: the cell joins them
    a = write_runs(tmp_path / "a.csv", [("freeze", 0, 0.95, 1.0), ("freeze", 1, 0.96, 1.1)])
    b = write_runs(tmp_path / "b.csv", [("freeze", 2, 0.94, 0.9)])
    res = run_grid(f"0.01 0.0={base}", f"0.05 1.0={a}+{b}")
    assert res.returncode == 0, res.stderr
    freeze = row_of(res.stdout, "0.05", "1.0", "freeze")
    assert freeze[3] == "0,1,2"
    assert freeze[4].startswith("95.0 ± ")
    # success − base per seed: +5, +6, +4 points → +5.0, interval leaves out 0
    assert freeze[8].startswith("**+5.0 ± ")
    # plans − base: 0, +0.1, −0.1 → 0.00, inside the noise (not bold)
    assert freeze[9].startswith("+0.00 ± ") and "**" not in freeze[9]
    assert row_of(res.stdout, "0.05", "1.0", "full")[3] == "not run"


def test_conflicting_tables_are_refused(tmp_path):
    a = write_runs(tmp_path / "a.csv", [("freeze", 0, 0.95, 1.0)])
    b = write_runs(tmp_path / "b.csv", [("freeze", 0, 0.94, 1.0)])
    res = run_grid(f"0.01 0.0={a}+{b}")
    assert res.returncode != 0
    assert "freeze seed 0" in res.stderr


@pytest.mark.parametrize("spec", ["0.01=x.csv", "0.01 0.0=does-not-exist.csv"])
def test_bad_cell_names_what_is_wrong(spec):
    res = run_grid(spec)
    assert res.returncode != 0
    assert ("expected" in res.stderr) or ("no such table" in res.stderr)
