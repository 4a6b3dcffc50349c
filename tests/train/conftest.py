"""The training tests' subprocesses share the test-wide compilation cache (``tests/conftest.py``)."""

from __future__ import annotations

import os

import pytest


@pytest.fixture
def subprocess_env():
    """Environment for ``python -m rtmr.cli`` subprocesses: CPU, and the shared compilation cache
    (the variables ``tests/conftest.py`` set for this process)."""
    return {**os.environ, "JAX_PLATFORMS": "cpu"}
