"""XLA flags that rtmr's own processes set for themselves.

Several seeds vmapped in one program (``num_seeds > 1``) can wedge XLA:CPU's intra-op thread pool
(Eigen) with JAX 0.10: every worker thread waits for work, the main thread waits for the result,
and the iteration never returns. Here it happened at Table 3 with 2 seeds on 3 of 3 tries and at the
quick preset with 2 seeds on 1 of 4; one seed never hung. Other projects report the same wedge on
vmapped programs, avoided by ``--xla_cpu_multi_thread_eigen=false``, which rtmr's command line and
Ray tasks set before JAX starts whenever a program trains more than one seed. It costs about 8 %
at one seed on the 2-core CPU (``docs/performance.md``). The flag only takes effect if it is set
before JAX's CPU backend starts; ``Trainer`` warns when it finds several seeds on a CPU without it.
"""

from __future__ import annotations

import os

SINGLE_THREADED_EIGEN = "--xla_cpu_multi_thread_eigen=false"


def eigen_threading_set() -> bool:
    """The user (or rtmr) has chosen Eigen's threading explicitly in ``XLA_FLAGS``."""
    return "xla_cpu_multi_thread_eigen" in os.environ.get("XLA_FLAGS", "")


def single_threaded_eigen() -> None:
    """Add ``--xla_cpu_multi_thread_eigen=false`` to ``XLA_FLAGS`` unless the option is already
    there (then the user's value stands). Call before JAX's backend starts."""
    if not eigen_threading_set():
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {SINGLE_THREADED_EIGEN}".strip()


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
