"""bench/gpu.py runs its real code path at a tiny size on any machine and prints its JSON."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_gpu_benchmark_prints_its_figures_at_a_tiny_size():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "gpu.py"), "--tiny", "--devices", "1", "4"],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout)
    assert body["tiny"] is True and body["env"] == "ToyMaze-v0" and body["preset"] == "smoke"
    assert [r["seeds"] for r in body["rows"]] == [1, 2]
    for row in body["rows"]:
        for label in ("untrained", "one_plan_per_episode"):
            assert row[f"steps_per_s_{label}"] > 0
            assert row[f"steps_per_s_per_seed_{label}"] == pytest.approx(row[f"steps_per_s_{label}"] / row["seeds"])
    hours = body["projected_hours_paper_runs"]
    assert hours["1"] == pytest.approx(4 * hours["4"]) and hours["1"] > 0
