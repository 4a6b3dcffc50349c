"""XLA flags that rtmr's own processes set for themselves.

Several seeds vmapped in one program (``num_seeds > 1``) can wedge XLA:CPU with JAX 0.10: the main
thread waits for a computation's completion that never comes while every worker thread is idle,
and the iteration never returns (``docs/performance.md`` has the tries and the ``gdb`` stacks).
Two flags lower the odds, and rtmr's command line and Ray tasks set both before JAX starts whenever
a program trains more than one seed (``multi_seed_flags``):

- ``--xla_cpu_multi_thread_eigen=false``, which other projects report avoids a wedge of vmapped
  programs; alone it did not stop ours (with it, 2 seeds at Table 3 ran on every try of the first days,
  then hung in 8 of 11 tries on a later day).
- ``--xla_cpu_enable_concurrency_optimized_scheduler=false``: with both, 2 seeds ran in 5 of 5 tries
  beside 2 of 2 hangs without it on the same day. 4 seeds still hung (1 of 1), so several seeds on
  a CPU are best trained as separate processes (``--seeds-per-run 1``, the default).

Neither changes a result, and at one seed they cost nothing measurable beyond this CPU's noise.
The flags only take effect if set before JAX's CPU backend starts; ``Trainer`` warns when it finds
several seeds on a CPU without them.
"""

from __future__ import annotations

import os

SINGLE_THREADED_EIGEN = "--xla_cpu_multi_thread_eigen=false"
SEQUENTIAL_SCHEDULER = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
MULTI_SEED_FLAGS = (SINGLE_THREADED_EIGEN, SEQUENTIAL_SCHEDULER)


def _option(flag: str) -> str:
    return flag.lstrip("-").partition("=")[0]


def multi_seed_flags_set() -> bool:
    """Every option of ``MULTI_SEED_FLAGS`` is in ``XLA_FLAGS`` (with rtmr's value or the user's)."""
    current = os.environ.get("XLA_FLAGS", "")
    return all(_option(flag) in current for flag in MULTI_SEED_FLAGS)


def multi_seed_flags() -> None:
    """Add each of ``MULTI_SEED_FLAGS`` to ``XLA_FLAGS`` unless its option is already there (then
    the user's value stands). Call before JAX's backend starts."""
    for flag in MULTI_SEED_FLAGS:
        current = os.environ.get("XLA_FLAGS", "")
        if _option(flag) not in current:
            os.environ["XLA_FLAGS"] = f"{current} {flag}".strip()


def seeds_per_program(args: list[str]) -> int:
    """The seeds one program will train, read from command-line words (``rtmr train --num-seeds N``,
    ``rtmr reproduce --seeds-per-run N``); 1 when not given or not a number."""
    for flag in ("--num-seeds", "--seeds-per-run"):
        for i, arg in enumerate(args):
            if arg == flag and i + 1 < len(args):
                value = args[i + 1]
            elif arg.startswith(f"{flag}="):
                value = arg.partition("=")[2]
            else:
                continue
            try:
                return int(value)
            except ValueError:
                return 1
    return 1
