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
