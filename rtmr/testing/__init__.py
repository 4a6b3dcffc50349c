"""Test helpers for rtmr environments, in the manner of ``jumanji.testing``.

``check_env_contract(env, params, select_action)`` checks the whole environment contract in one
call; ``FakePlanningEnv`` is a tiny ``PlanningEnvironment``; ``rollout`` (batched, automatic
reset) and ``scripted`` (one environment through given actions) run episodes; ``gridworld`` holds
small maps and state edits for the Warehouse and Evade tests, ``glide`` state edits for Glide's.
"""

from rtmr.testing.contract import check_env_contract
from rtmr.testing.fake import FakeParams, FakePlanningEnv, FakeState
from rtmr.testing.rollout import Trajectory, random_action, rollout, rollout_fn, scripted

__all__ = [
    "FakeParams",
    "FakePlanningEnv",
    "FakeState",
    "Trajectory",
    "check_env_contract",
    "random_action",
    "rollout",
    "rollout_fn",
    "scripted",
]
