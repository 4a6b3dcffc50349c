"""``rtmr reproduce --ray`` on a real local Ray cluster that the test starts and stops itself.

The cluster is one head node bound to 127.0.0.1 with 2 CPUs, so two worker processes train at a
time (``--cpus-per-run 1``). One run's worker is killed with SIGKILL after its first checkpoint
(``tests/ray_hooks/sitecustomize.py``, on the cluster's path); Ray retries the task and the run must finish from its checkpoint with the
metrics of an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from rtmr.sweep.cluster import EXTRA, Block, plan_blocks, side_file
from rtmr.sweep.specs import RunSpec

KILLED = "warehouse/full/seed1"
SMOKE_STEPS = 768  # three stages of 256 steps


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    """``ray start --head --block`` on 127.0.0.1 with token authentication; stopped by SIGTERM to
    that process alone (``ray stop`` would stop every Ray cluster of this user on the machine)."""
    pytest.importorskip("ray")
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="rtmr-ray-", dir="/tmp")  # short: Ray's Unix sockets live here
    env = {
        **os.environ,
        "RAY_AUTH_TOKEN": secrets.token_hex(32),
        # Ray otherwise swaps 127.0.0.1 for the machine's reachable address; this keeps it on loopback.
        "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
        "RAY_USAGE_STATS_ENABLED": "0",
        "JAX_PLATFORMS": "cpu",
        "RTMR_RAY_TEST_SIGKILL_RUN": KILLED,
        "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1] / "ray_hooks"),
                                       *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    ray_cli = Path(sys.executable).with_name("ray")
    log = open(Path(temp) / "head.log", "w+")
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--block", "--node-ip-address", "127.0.0.1", "--port", str(port),
         "--ray-client-server-port", str(_free_port()), "--num-cpus", "2", "--num-gpus", "0",
         "--include-dashboard=false", "--disable-usage-stats", "--temp-dir", temp],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "Ray runtime started" not in Path(log.name).read_text():
            assert head.poll() is None, Path(log.name).read_text()
            assert time.monotonic() < deadline, "the Ray head did not start in 120 s"
            time.sleep(0.5)
        yield {"address": f"127.0.0.1:{port}", "env": env}
    finally:
        head.send_signal(signal.SIGTERM)  # --block: the head stops its own processes
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)


def rtmr_cli(env, *args, timeout=600):
    return subprocess.run([sys.executable, "-m", "rtmr.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def _records(folder: Path) -> list[dict]:
    from rtmr.train.records import read_records

    return [{k: v for k, v in r.items() if k not in ("time", "sps")} for r in read_records(folder)]


def _summaries(folder: Path) -> list[dict]:
    from rtmr.eval.runs import evaluation_path

    return [s["summary"] for s in json.loads(evaluation_path(folder, "20", 16).read_text())["seeds"]]


@pytest.mark.slow
def test_ray_reproduction_survives_a_sigkilled_worker_and_a_second_run_trains_nothing(cluster, tmp_path):
    from rtmr.eval.runs import evaluate_run
    from rtmr.train.config import RunOptions
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset

    # The uninterrupted run to compare with, trained first: its compiled programs go into the
    # persistent compilation cache that the workers share, so they do not compile them again.
    reference = tmp_path / "reference"
    train_run(preset("smoke", env="Warehouse-v2", method="full", seed=1),  # what reproduce trains
              RunOptions(out=reference, final_eval=False, progress=False, tensorboard=False))
    evaluate_run(reference, episodes=16, delay="20", batch=512, deterministic=True, progress=False)

    out = tmp_path / "repro"
    command = ["reproduce", "--ray", cluster["address"], "--env", "warehouse", "--preset", "smoke", "--seeds", "2",
               "--methods", "full,freeze", "--cpus-per-run", "1", "--out", str(out), "--no-progress"]
    first = rtmr_cli(cluster["env"], *command)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "ray: 4 tasks" in first.stdout and "4 tasks done, 0 failed" in first.stdout

    # The killed run: killed once, after a checkpoint and before the end, then resumed by Ray's retry.
    killed = out / KILLED
    kill = json.loads(side_file(killed, ".sigkilled").read_text())
    assert 0 < kill["env_steps"] < SMOKE_STEPS
    log = side_file(killed, ".log").read_text()
    attempts = [line.split(" pid ")[1] for line in log.splitlines() if line.startswith("--- ") and " pid " in line]
    assert len(attempts) == 2 and attempts[0] == str(kill["pid"]) != attempts[1], log[-3000:]
    assert "attempt 2: its last worker died" in first.stdout
    # The retry resumed from the checkpoint: it did not train from zero (which would give the same
    # numbers too: training is deterministic).
    second = log.split("\n--- ")[1]  # the second attempt
    resumed = re.search(rf"resuming\s+{re.escape(str(killed))}\s+from\s+\S+\s+at\s+([\d,]+)\s+steps", second)
    assert resumed and int(resumed.group(1).replace(",", "")) >= kill["env_steps"], second[:2000]
    assert "stage 1/3" not in second
    # Two workers: besides the killed one, the tasks ran in at least two worker processes.
    runs = [out / "warehouse" / m / f"seed{s}" for m in ("full", "freeze") for s in (0, 1)]
    pids = {json.loads(side_file(r, ".lock").read_text())["pid"] for r in runs}
    assert len(pids - {kill["pid"]}) >= 2

    # ... and it is the uninterrupted run: every record and the evaluation.
    assert _records(killed) == _records(reference)
    assert [r["step"] for r in _records(killed) if r["kind"] == "train"] == list(range(128, SMOKE_STEPS + 1, 128))
    assert _summaries(killed) == _summaries(reference)
    rows = (out / "warehouse" / "table.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 and all(r.split(",")[2] == "2" for r in rows[1:])
    assert "Full Method" in (out / "warehouse" / "table.md").read_text()

    # A second invocation: nothing is trained or evaluated again, no file changes.
    files = {p: p.stat().st_mtime_ns for p in out.glob("warehouse/*/seed*/**/*") if p.is_file()}
    again = rtmr_cli(cluster["env"], *command)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "4 already evaluated, 0 to train" in again.stdout and "ray: 0 tasks" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in files} == files

    # A folder that holds another run is refused before anything starts (exit 2) ...
    broken = out / "warehouse" / "fixed-10" / "seed0"
    shutil.copytree(out / "warehouse" / "freeze" / "seed0", broken)
    (broken / "trained.json").unlink()
    for path in broken.glob("evaluation_*.json"):
        path.unlink()
    refused = rtmr_cli(cluster["env"], *command, "--methods", "full,fixed-10", "--seeds", "1")
    assert refused.returncode == 2 and "method: 'freeze' -> 'fixed-10'" in refused.stderr, refused.stderr[-3000:]
    # ... and a run that fails inside its task (the config is fixed-10's, the checkpoint freeze's,
    # so resuming it is refused): the others are unaffected, the summary names it with its log,
    # and the command exits 1.
    from rtmr.sweep.specs import BOTH, RunSpec, Sweep
    from rtmr.train.config import config_hash, to_json
    from rtmr.train.presets import preset

    config = Sweep(preset("smoke"), BOTH).config(RunSpec("warehouse", "fixed-10", 0))
    body = json.loads((broken / "config.json").read_text())
    (broken / "config.json").write_text(json.dumps({**body, "config_hash": config_hash(config),
                                                    "config": to_json(config)}))
    failing = rtmr_cli(cluster["env"], *command, "--methods", "full,fixed-10", "--seeds", "1")
    assert failing.returncode == 1, failing.stdout[-3000:] + failing.stderr[-3000:]
    assert "ray: 1 tasks" in failing.stdout and "0 tasks done, 1 failed" in failing.stdout
    log = side_file(broken, ".log")
    message = "warehouse fixed-10 seed 0: CheckpointError: checkpoint"
    assert message in failing.stdout, failing.stdout[-3000:]
    assert f"log: {log}" in failing.stdout and "belongs to another configuration" in log.read_text()
    assert "rtmr reproduce: 1 run(s) failed: warehouse fixed-10 seed 0" in failing.stderr


def test_a_block_of_seeds_is_split_into_the_run_folders_of_single_seeds(tmp_path):
    """What a ``--seeds-per-run 2`` task does after training, on the toy maze (in-process, no Ray)."""
    import jax
    import numpy as np

    from rtmr.sweep.cluster import split_block
    from rtmr.eval.runs import evaluate_run
    from rtmr.train.config import RunOptions, config_hash
    from rtmr.train.policy import load_config, load_policy
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset
    from rtmr.train.records import read_records

    block = Block("warehouse", "full", (3, 4))  # the names only place the folders
    source = block.folder(tmp_path)
    train_run(preset("smoke", env="ToyMaze-v0", seed=3, num_seeds=2),
              RunOptions(out=source, final_eval=False, progress=False, tensorboard=False))
    split_block(block, tmp_path)
    both = load_policy(source, seed_index=None).policy_apply.params
    for index, seed in enumerate((3, 4)):
        folder = tmp_path / "warehouse" / "full" / f"seed{seed}"
        alone = preset("smoke", env="ToyMaze-v0", seed=seed)
        assert json.loads((folder / "config.json").read_text())["config_hash"] == config_hash(alone)
        assert load_config(folder) == alone and (folder / "trained.json").exists()
        mine = [r for r in read_records(source) if r["seed"] == seed]
        assert read_records(folder) == mine and len((folder / "train.csv").read_text().splitlines()) == 1 + 6
        params = load_policy(folder).policy_apply.params
        jax.tree.map(lambda a, b, i=index: np.testing.assert_array_equal(a, b[i]), params, both)
        body = evaluate_run(folder, episodes=4, delay="20", batch=4, progress=False)
        assert [s["seed"] for s in body["seeds"]] == [seed]
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    split_block(block, tmp_path)  # again: the finished seed folders are left alone
    assert {p: p.stat().st_mtime_ns for p in before} == before


def test_blocks_cut_runs_of_consecutive_untrained_seeds():
    pending = [RunSpec("evade", "full", s) for s in (0, 1, 2, 3, 5, 6)]
    trained = {RunSpec("evade", "full", 3)}
    assert plan_blocks(pending, trained, 2) == [
        Block("evade", "full", (3,)), Block("evade", "full", (0, 1)), Block("evade", "full", (2,)),
        Block("evade", "full", (5, 6))]
    assert Block("evade", "full", (5, 6)).folder(Path("o")) == Path("o/evade/full/seeds5-6")
    assert Block("evade", "full", (5,)).folder(Path("o")) == Path("o/evade/full/seed5")


def test_ray_flags_refuse_bad_values_with_their_names(tmp_path, capsys, monkeypatch):
    from rtmr.cli import main

    out = tmp_path / "never"
    cases = [
        (["--ray", "--seeds-per-run", "0"], "seeds_per_run=0 is not allowed"),  # a bare --ray, then a flag
        (["--ray", "local", "--cpus-per-run", "0"], "cpus_per_run=0.0 is not allowed"),
        (["--seeds-per-run", "4"], "seeds_per_run=4 is not allowed without --ray"),
        (["--ray", "nowhere"], "ray='nowhere' is not allowed"),
    ]
    for args, message in cases:
        with pytest.raises(SystemExit) as exit_info:
            main(["reproduce", "--preset", "smoke", "--out", str(out), *args])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert f"rtmr reproduce: error: {message}" in err, err
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    with pytest.raises(SystemExit) as exit_info:
        main(["reproduce", "--preset", "smoke", "--out", str(out), "--ray"])
    assert exit_info.value.code == 2
    assert f"Ray is not installed; install the extra: {EXTRA}" in capsys.readouterr().err
    assert not out.exists()


def test_an_address_where_nothing_answers_is_refused_at_once(tmp_path, capsys):
    pytest.importorskip("ray")
    from rtmr.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["reproduce", "--preset", "smoke", "--out", str(tmp_path / "never"), "--ray", f"127.0.0.1:{_free_port()}"])
    assert exit_info.value.code == 2
    assert "nothing answers at 127.0.0.1:" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_a_held_lock_keeps_a_second_task_out_until_its_holder_is_killed(tmp_path):
    from rtmr.sweep.cluster import locked

    lock = tmp_path / "seed0.lock"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom pathlib import Path\nfrom rtmr.sweep.cluster import locked\n"
         "with locked([Path(sys.argv[1])]) as busy:\n    assert busy is None\n    print('held', flush=True)\n"
         "    time.sleep(600)", str(lock)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        with locked([tmp_path / "seed1.lock", lock]) as busy:
            assert busy is not None and busy["pid"] == holder.pid
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
        with locked([lock]) as busy:  # the kernel released the dead holder's lock
            assert busy is None and json.loads(lock.read_text())["pid"] == os.getpid()
    finally:
        if holder.poll() is None:
            holder.kill()
            holder.wait()


def test_importing_rtmr_and_its_commands_does_not_import_ray():
    code = ("import sys, rtmr.cli, rtmr.results.commands, rtmr.sweep.reproduce, rtmr.sweep.cluster\n"
            "assert 'ray' not in sys.modules, 'ray was imported'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
