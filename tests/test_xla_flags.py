"""The XLA flag rtmr sets before JAX starts when a program vmaps several seeds."""

from __future__ import annotations

import dataclasses
import warnings

import pytest

from rtmr import xla_flags


@pytest.mark.parametrize(
    "args, seeds",
    [
        (["train", "--num-seeds", "4"], 4),
        (["train", "--num-seeds=2", "--seed", "3"], 2),
        (["reproduce", "--seeds-per-run", "5"], 5),
        (["train", "--seed", "7"], 1),
        (["train", "--num-seeds", "many"], 1),  # left for the command's own error
    ],
)
def test_seeds_per_program_reads_the_command_line(args, seeds):
    assert xla_flags.seeds_per_program(args) == seeds


def test_single_threaded_eigen_adds_the_flag_once_and_keeps_a_users_choice(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_dump_to=/tmp/x")
    xla_flags.single_threaded_eigen()
    xla_flags.single_threaded_eigen()
    assert xla_flags.SINGLE_THREADED_EIGEN in __import__("os").environ["XLA_FLAGS"]
    assert __import__("os").environ["XLA_FLAGS"].count("xla_cpu_multi_thread_eigen") == 1
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=true")
    xla_flags.single_threaded_eigen()
    assert __import__("os").environ["XLA_FLAGS"] == "--xla_cpu_multi_thread_eigen=true"


def test_trainer_warns_about_vmapped_seeds_without_the_flag(monkeypatch):
    from rtmr.train.loop import Trainer
    from rtmr.train.presets import preset

    config = preset("smoke", env="ToyMaze-v0")
    monkeypatch.setenv("XLA_FLAGS", "")
    with pytest.warns(RuntimeWarning, match="xla_cpu_multi_thread_eigen"):
        Trainer(dataclasses.replace(config, num_seeds=2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Trainer(config)  # one seed: nothing to warn about
        monkeypatch.setenv("XLA_FLAGS", xla_flags.SINGLE_THREADED_EIGEN)
        Trainer(dataclasses.replace(config, num_seeds=2))
