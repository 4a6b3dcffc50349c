"""The toy maze by itself (its real-time rules are in ``tests/core/test_realtime.py``)."""

from __future__ import annotations

from rtmr.envs.toy_maze import DEFAULT_LAYOUT, OPEN_ROOM, ToyMaze
from rtmr.testing import check_env_contract


def test_toy_maze_keeps_the_environment_contract():
    for layout in (OPEN_ROOM, DEFAULT_LAYOUT):
        env = ToyMaze(layout)
        check_env_contract(env, env.default_params(horizon=10))
