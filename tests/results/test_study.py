"""The study scripts' shared command line (rtmr.results.study)."""

from __future__ import annotations

import pytest

from rtmr.results.study import reproduce_flags, study_arguments


def test_render_only_and_ray_are_read_and_ray_becomes_reproduce_flags():
    args = study_arguments("doc", [])
    assert not args.render and not args.ray and reproduce_flags(args) == []
    args = study_arguments("doc", ["--render", "--ray"])
    assert args.render and reproduce_flags(args) == ["--ray", "local", "--cpus-per-run", "1"]


def test_an_unknown_flag_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_info:
        study_arguments("doc", ["--seeds", "3"])
    assert exit_info.value.code == 2 and "--seeds" in capsys.readouterr().err
