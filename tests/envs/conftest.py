"""Fixtures for the gridworld tests (maps and state edits: ``rtmr.testing.gridworld``)."""

from __future__ import annotations

import pytest

from rtmr.envs.evade import Evade
from rtmr.envs.warehouse import Warehouse


@pytest.fixture(scope="module")
def warehouse():
    env = Warehouse()
    return env, env.default_params()


@pytest.fixture(scope="module")
def evade():
    env = Evade()
    return env, env.default_params()
