"""``rtmr reproduce``: a sweep's flags, and every ``rtmr train`` flag for the runs' base config.

The sweep's own flags (``ReproduceCommand``) are read first; every other word goes to the parser of
``rtmr train`` (``rtmr.train.commands``) with the same ``--preset``, so a sweep's runs can be given
anything one run can (``--plan-cost``, ``--options``, ``--learning-rate``, ``--total-steps``, ...)
and a run of a sweep is exactly the run ``rtmr train`` would make. Bad input exits 2
(``rtmr.cli``), failed runs 1.
"""

from __future__ import annotations

import dataclasses
import sys

import tyro

from rtmr.core.validation import ConfigError
from rtmr.train.presets import PresetName

#: ``rtmr train`` flags that a sweep sets itself, and the sweep's flag to use instead.
AXES = {"--method": "--methods", "--seed": "--first-seed and --seeds", "--num-seeds": "--seeds-per-run",
        "--resume": "nothing: a sweep always resumes"}


@dataclasses.dataclass(frozen=True)
class ReproduceCommand:
    """Train, evaluate and tabulate every method for every seed; resumable. Every ``rtmr train``
    flag is accepted too and applies to every run (rtmr train --help)."""

    env: str = "both"
    """Environments, comma-separated: any registered name (a name without its version is the
    newest), or both (Warehouse and Evade)."""
    preset: PresetName = "quick"
    """smoke, quick, medium or paper; its values are the defaults of every setting."""
    seeds: int | None = None
    """Seeds per method (default the preset's: smoke 2, quick 3, medium 5, paper 20)."""
    methods: str = "all"
    """"all" (the paper's seven) or a comma-separated list."""
    out: str = "results/quick"
    """Output folder; what is already in it is reused."""
    episodes: int | None = None
    """Evaluation episodes per seed (default the preset's)."""
    delay: str = "20"
    """δ at evaluation: an integer, uniform:LOW:HIGH or categorical:D=W,..."""
    eval_batch: int = 512
    """Evaluation episodes run together."""
    first_seed: int = 0
    progress: bool = True
    tables_only: bool = False
    """Train and evaluate nothing; tabulate the evaluations already in OUT."""
    ray: str | None = None
    """Run each (env, method, block of seeds) as a Ray task: --ray alone, local, auto, HOST:PORT."""
    cpus_per_run: float = 1.0
    gpus_per_run: float = 0.0
    seeds_per_run: int = 1
    max_retries: int = 3


def parse(argv: list[str]) -> tuple[ReproduceCommand, object]:
    """``argv`` (the words after ``rtmr reproduce``) as the sweep's flags and the base ``TrainConfig``."""
    from rtmr.train.commands import parse as parse_train

    command, rest = tyro.cli(ReproduceCommand, args=argv, prog="rtmr reproduce", return_unknown_args=True)
    for word in rest:
        flag = word.partition("=")[0]
        if flag in AXES:
            raise ConfigError(f"{flag} is not allowed in a sweep: use {AXES[flag]}")
    base, _ = parse_train(["--preset", command.preset, *rest], prog="rtmr reproduce").resolved()
    return command, base


def main(argv: list[str]) -> None:
    """``rtmr reproduce ARGS``."""
    from rtmr.sweep import reproduce as sweep
    from rtmr.sweep.cluster import RunsFailed

    command, base = parse(argv)
    try:
        sweep.reproduce(**dataclasses.asdict(command), config=base)
    except RunsFailed as err:
        print(f"rtmr reproduce: {err}", file=sys.stderr)
        raise SystemExit(1) from None


def reproduce() -> None:
    """Train, evaluate and tabulate every method for every seed; resumable (rtmr reproduce --help)."""
    # The entry ``rtmr --help`` lists; ``rtmr.cli`` hands ``rtmr reproduce ARGS`` to ``main``.
    main([])
