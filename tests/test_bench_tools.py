"""The profiling and side-by-side benchmark scripts run their real code paths (nothing here is timed)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))


@pytest.mark.slow
def test_the_profile_prints_every_piece_at_a_tiny_size():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "profile_training.py"), "--env", "toymaze",
                          "--preset", "smoke", "--repeats", "1"], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout)
    assert body["preset"] == "smoke" and body["env"] == "ToyMaze-v0"
    pieces = body["pieces"]
    for name in ("rollout/network_forward", "rollout/observation", "update/loss_value_and_grad", "update/optimizer"):
        assert pieces[name]["seconds"] > 0, name
    assert pieces["update/loss_value_and_grad"]["flops"] > pieces["update/network_forward"]["flops"] > 0
    assert set(body["per_iteration_seconds"]) <= set(pieces)
    assert body["matmul_peak_gflop_per_s"]["float32"] > 0


def test_compare_exports_a_commit_and_runs_its_own_tree(tmp_path):
    import compare

    commit = compare.export("HEAD", tmp_path)
    assert len(commit) == 40 and (tmp_path / "rtmr" / "__init__.py").exists()
    assert (tmp_path / "bench" / "train_throughput.py").exists()
    with pytest.raises(subprocess.CalledProcessError):
        compare.export("no-such-revision", tmp_path / "x")


def test_the_plan_cost_benchmark_times_real_plans_and_the_search_alone():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "plan_cost.py"), "--env", "evade", "--states", "4",
                          "--repeats", "1", "--chunks", "1", "2"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout)
    assert body["env"] == "Evade" and body["grid"] == [80, 80]
    assert [r["plans_per_call"] for r in body["rows"]] == [1, 2]
    assert all(r["plan_ms_per_plan"] > 0 and r["bfs_ms_per_plan"] > 0 for r in body["rows"])


def test_the_plan_cost_benchmark_times_mppi_with_its_work_and_an_option():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "plan_cost.py"), "--env", "glide", "--states", "2",
                          "--repeats", "1", "--chunks", "1", "--options", "plan_samples=64"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout)
    assert body["env"] == "Glide" and body["planner"] == "mppi" and body["grid"] is None
    assert body["options"] == {"plan_samples": 64} and body["work_per_plan"] == 64 * 20 * 3
    assert body["rows"][0]["plan_ms_per_plan"] > 0 and "bfs_ms_per_plan" not in body["rows"][0]


def test_the_conv_layout_variants_compute_the_networks_function():
    import jax
    import jax.numpy as jnp

    import conv_layouts

    keys = jax.random.split(jax.random.PRNGKey(1), 5)
    image = jax.random.randint(keys[0], (3, 32, 32, 5), 0, 256).astype(jnp.uint8)
    params = (jax.random.normal(keys[1], (80, 16)), jax.random.normal(keys[4], (16,)),
              jax.random.normal(keys[2], (144, 32)), jnp.full(32, 0.1), jax.random.normal(keys[3], (512, 128)))
    want = conv_layouts.today(params, image)
    scale = float(jnp.abs(want).max())
    assert scale > 0
    for name, variant in conv_layouts.VARIANTS.items():
        error = float(jnp.abs(variant(params, image) - want).max())
        assert error <= 1e-5 * scale, (name, error, scale)  # float32 summation order only
    broken = (params[0], params[1], params[2][::-1], params[3], params[4])  # a kernel in the wrong order
    assert float(jnp.abs(conv_layouts.s2d_explicit(broken, image) - want).max()) > 1e-3 * scale
