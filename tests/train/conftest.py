"""Training tests compile the same programs several times (one per run or seed); a persistent
compilation cache shared by the test process and its subprocesses makes the repeats cheap."""

from __future__ import annotations

import os
import tempfile

import jax
import pytest

CACHE_DIR = os.path.join(tempfile.gettempdir(), "rtmr-test-jax-cache")
CACHE_ENV = {
    "JAX_COMPILATION_CACHE_DIR": CACHE_DIR,
    "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
    "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
}

jax.config.update("jax_compilation_cache_dir", CACHE_DIR)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


@pytest.fixture
def subprocess_env():
    """Environment for ``python -m rtmr.cli`` subprocesses: CPU, and the shared compilation cache."""
    return {**os.environ, "JAX_PLATFORMS": "cpu", **CACHE_ENV}
