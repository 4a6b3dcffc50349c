"""Checkpoints and resumption: kill -9 and continue; refuse other configs and damaged files."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from rtmr.core.validation import ConfigError
from rtmr.train import checkpoint as ckpt
from rtmr.cli import main as rtmr_main
from rtmr.train.commands import parse
from rtmr.train.loop import train_run
from rtmr.train.records import read_records

from .helpers import folder_digest, options, tiny_config, train_rows

CLI_ARGS = ["--env", "toymaze", "--preset", "smoke", "--total-steps", "3840", "--checkpoint-every-s", "0",
            "--no-progress", "--no-tensorboard"]


def _cli(out, *extra):
    return [sys.executable, "-m", "rtmr.cli", "train", *CLI_ARGS, "--out", str(out), *extra]


def test_kill_9_then_resume_continues_exactly(tmp_path, subprocess_env):
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli(out), env=subprocess_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 240
    try:
        while not [c for c in ckpt.list_checkpoints(out / "checkpoints") if c.stage_end is None]:
            assert proc.poll() is None, proc.stdout.read().decode()
            assert time.monotonic() < deadline, "no checkpoint appeared"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "final_eval.json").exists(), "the run ended before it was killed"
    killed_at = ckpt.list_checkpoints(out / "checkpoints")[-1].env_steps
    assert 0 < killed_at < 3840

    resumed = subprocess.run(_cli(out, "--resume"), env=subprocess_env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert "resuming" in resumed.stderr and (out / "final_eval.json").exists()
    # a log file sees where the run stands at each evaluation (rich may wrap the line)
    assert re.search(r"\[\d+\.\d % of 3,840 steps, [\d,]+ steps/s, \d+ (s|min) left\]", " ".join(resumed.stderr.split()))

    rows = train_rows(read_records(out))
    # Three stages of 1280 steps, 10 iterations of 128 each: no gap, no repeat.
    assert [r["step"] for r in rows] == list(range(128, 3841, 128))
    assert [r["delay"] for r in rows] == [2] * 10 + [10] * 10 + [20] * 10
    # The resumed run is the uninterrupted run: same config, same metrics at every iteration.
    config, _ = parse(CLI_ARGS).resolved()
    train_run(config, options(tmp_path / "reference"))
    assert rows == train_rows(read_records(tmp_path / "reference"))


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    train_run(tiny_config(), options(out))
    return out


def _without_clock(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in ("time", "sps")} for r in records]


@pytest.mark.parametrize("crash", ["after the next stage started", "between a stage's end record and its checkpoint"])
def test_a_crash_at_a_stage_boundary_neither_loses_nor_doubles_a_record(finished_run, tmp_path, crash):
    """A run killed where records and the newest checkpoint share a step: resumed, its records are
    the uninterrupted run's, one for one."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    records = read_records(run)
    found = ckpt.list_checkpoints(run / "checkpoints")
    first_end = next(c for c in found if c.stage_end == 0)
    if crash == "after the next stage started":
        # Stage 1's start record (and any start evaluation) were written after stage 0's
        # checkpoint, at the same step; the process died before the next checkpoint.
        keep_to = sum(r["step"] <= first_end.env_steps for r in records)
        assert records[keep_to - 1].get("stage") == 1
        newest = first_end
    else:
        # Stage 0's end record was written; its checkpoint was not.
        keep_to = next(i for i, r in enumerate(records) if r.get("stage") == 0 and r.get("event") == "end") + 1
        newest = found[found.index(first_end) - 1]
    assert records[keep_to - 1]["step"] == first_end.env_steps
    for c in found:
        if c.env_steps > newest.env_steps or (c is not newest and c.env_steps == newest.env_steps):
            c.path.unlink()
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records[:keep_to]))
    for path in run.glob("final_eval*.json"):
        path.unlink()
    train_run(tiny_config(), options(run, resume=True))
    assert _without_clock(read_records(run)) == _without_clock(records)


def test_resume_with_another_config_is_refused_and_nothing_changes(finished_run):
    before = folder_digest(finished_run)
    other = tiny_config(ppo=dataclasses.replace(tiny_config().ppo, num_envs=4))
    with pytest.raises(ConfigError, match=r"different configuration: .*ppo.num_envs: 8 -> 4"):
        train_run(other, options(finished_run, resume=True))
    assert folder_digest(finished_run) == before


def test_corrupt_checkpoint_is_refused_and_nothing_changes(finished_run, tmp_path):
    run = tmp_path / "copy"
    import shutil

    shutil.copytree(finished_run, run)
    newest = ckpt.list_checkpoints(run / "checkpoints")[-1].path
    data = bytearray(newest.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte inside the payload
    newest.write_bytes(bytes(data))
    before = folder_digest(run)
    with pytest.raises(ckpt.CheckpointError, match="corrupt"):
        train_run(tiny_config(), options(run, resume=True))
    newest.write_bytes(bytes(data[: len(data) // 3]))  # a truncated file
    before = folder_digest(run)
    with pytest.raises(ckpt.CheckpointError, match="corrupt"):
        train_run(tiny_config(), options(run, resume=True))
    assert folder_digest(run) == before


def test_new_run_into_a_used_folder_and_resume_of_nothing_are_refused(finished_run, tmp_path):
    before = folder_digest(finished_run)
    with pytest.raises(ConfigError, match="already holds a run"):
        train_run(tiny_config(), options(finished_run))
    assert folder_digest(finished_run) == before
    with pytest.raises(ConfigError, match="no config.json"):
        train_run(tiny_config(), options(tmp_path / "empty", resume=True))


def test_checkpoint_round_trip_and_atomic_names(finished_run):
    found = ckpt.list_checkpoints(finished_run / "checkpoints")
    assert [c.stage_end for c in found if c.stage_end is not None] == [0, 1, 2]
    assert not list((finished_run / "checkpoints").glob("*.tmp"))
    data = ckpt.read(found[-1].path)
    assert data["meta"]["env_steps"] == 384 and data["meta"]["stage"] == 2
    assert set(ckpt.state_dict(data)) == {"params", "opt_state", "env", "key", "env_steps", "iteration"}


def test_command_line_names_a_bad_value(tmp_path, capsys):
    def train(*args):
        rtmr_main(["train", "--preset", "smoke", "--no-progress", *args])

    with pytest.raises(SystemExit) as exit_info:
        train("--env", "toymaze", "--out", str(tmp_path / "x"), "--num-envs", "3")
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("rtmr train: error: ") and "num_envs=3 is not allowed" in err
    with pytest.raises(SystemExit):
        train("--env", "nowhere", "--out", str(tmp_path / "y"))
    assert "unknown environment 'nowhere'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train("--env", "toymaze", "--method", "fixed", "--out", str(tmp_path / "z"))
    assert "fixed-N" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "z").exists()
