"""Test-wide settings: JAX on the CPU and a persistent compilation cache.

Many tests compile the same programs more than once (one per run, seed or subprocess); the cache,
shared with the ``python -m rtmr.cli`` subprocesses through the environment, makes repeats cheap.
"""

import os
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", os.path.join(tempfile.gettempdir(), "rtmr-test-jax-cache"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")
# Tests vmap seeds; on XLA:CPU that can wedge the runtime (rtmr.xla_flags), so as rtmr's
# own command line does for such programs, its multi-seed flags are set here (before JAX starts; the
# import comes after the settings above because importing rtmr imports JAX, which reads them).
from rtmr.xla_flags import multi_seed_flags  # noqa: E402

multi_seed_flags()


def pytest_collection_modifyitems(config, items):
    """Start the longest tests first, so that with ``-n 2`` one worker runs the end-to-end
    reproduction while the other works through the rest (the order is the same on every worker)."""
    first = ("test_smoke_reproduction", "test_ppo_beats_a_random_policy", "test_ray_reproduction",
             "test_kill_9_then_resume")
    items.sort(key=lambda item: next((i for i, name in enumerate(first) if item.name.startswith(name)), len(first)))
