"""The XLA flags rtmr sets before JAX starts when a program vmaps several seeds."""

from __future__ import annotations

import dataclasses
import os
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


def test_multi_seed_flags_are_added_once_and_keep_a_users_choice(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_dump_to=/tmp/x")
    assert not xla_flags.multi_seed_flags_set()
    xla_flags.multi_seed_flags()
    xla_flags.multi_seed_flags()
    flags = os.environ["XLA_FLAGS"]
    assert flags.startswith("--xla_dump_to=/tmp/x ")
    for flag in xla_flags.MULTI_SEED_FLAGS:
        assert flags.count(flag.partition("=")[0]) == 1
    assert xla_flags.multi_seed_flags_set()
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=true")
    assert not xla_flags.multi_seed_flags_set()  # one of the two is still missing
    xla_flags.multi_seed_flags()
    assert os.environ["XLA_FLAGS"] == f"--xla_cpu_multi_thread_eigen=true {xla_flags.SEQUENTIAL_SCHEDULER}"


def test_trainer_warns_about_vmapped_seeds_on_a_cpu_more_loudly_without_the_flags(monkeypatch):
    from rtmr.train.loop import Trainer
    from rtmr.train.presets import preset

    config = preset("smoke", env="ToyMaze-v0")
    monkeypatch.setenv("XLA_FLAGS", "")
    with pytest.warns(RuntimeWarning, match="xla_cpu_enable_concurrency_optimized_scheduler"):
        Trainer(dataclasses.replace(config, num_seeds=2))
    monkeypatch.setenv("XLA_FLAGS", xla_flags.SINGLE_THREADED_EIGEN)
    with pytest.warns(RuntimeWarning, match="xla_cpu_multi_thread_eigen"):
        Trainer(dataclasses.replace(config, num_seeds=2))  # one flag of two is not enough
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Trainer(config)  # one seed: nothing to warn about
    monkeypatch.setenv("XLA_FLAGS", " ".join(xla_flags.MULTI_SEED_FLAGS))
    with pytest.warns(RuntimeWarning, match="can hang XLA:CPU even with") as caught:
        Trainer(dataclasses.replace(config, num_seeds=2))  # the flags help, but are not a fix
    assert "without" not in str(caught[0].message)
