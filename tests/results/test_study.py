"""The study scripts' shared command line (rtmr.results.study)."""

from __future__ import annotations

import pytest

from rtmr.results.study import reproduce_flags, study_arguments


def test_render_only_and_ray_are_read_and_ray_becomes_reproduce_flags():
    args = study_arguments("doc", [])
    assert not args.render and not args.ray and reproduce_flags(args) == []
    args = study_arguments("doc", ["--render", "--ray"])
    assert args.render and reproduce_flags(args) == ["--ray", "local", "--cpus-per-run", "1"]


def test_run_study_trains_with_the_flags_then_renders_and_render_only_skips_training():
    from rtmr.results.study import run_study

    calls = []
    run_study("doc", lambda flags: calls.append(("train", flags)), lambda: calls.append(("render",)), ["--ray"])
    assert calls == [("train", ["--ray", "local", "--cpus-per-run", "1"]), ("render",)]
    calls.clear()
    run_study("doc", lambda flags: calls.append(("train", flags)), lambda: calls.append(("render",)), ["--render"])
    assert calls == [("render",)]


def test_an_unknown_flag_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_info:
        study_arguments("doc", ["--seeds", "3"])
    assert exit_info.value.code == 2 and "--seeds" in capsys.readouterr().err


def test_publish_adds_a_folders_rows_once_and_refuses_a_disagreeing_one(tmp_path):
    import json

    from rtmr.core.validation import ConfigError
    from rtmr.results import table
    from rtmr.results.study import publish
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset
    from rtmr.train.config import RunOptions

    run = tmp_path / "out" / "run"
    train_run(preset("smoke", env="toymaze", method="full", seed=0),
              RunOptions(out=run, progress=False, tensorboard=False))
    runs = tmp_path / "runs.csv"
    added = publish([str(tmp_path / "out")], str(runs))
    assert added >= 1 and len(table.read(runs)) == added
    assert set(table.read(runs)["env"]) == {"ToyMaze-v0"}
    assert publish([str(tmp_path / "out")], str(runs)) == 0 and len(table.read(runs)) == added
    final = run / "final_eval.json"  # the same evaluation with other numbers: refused, nothing written
    body = json.loads(final.read_text())
    for seed in body["seeds"]:
        seed["success_rate"], seed["timeout_rate"] = seed["timeout_rate"], seed["success_rate"]
    for part in ("sampled", "deterministic"):
        if isinstance(body.get(part), dict):
            for seed in body[part]["seeds"]:
                seed["success_rate"], seed["timeout_rate"] = seed["timeout_rate"], seed["success_rate"]
    final.write_text(json.dumps(body))
    before = runs.read_text()
    with pytest.raises(ConfigError):
        publish([str(tmp_path / "out")], str(runs))
    assert runs.read_text() == before
