"""``rtmr.make`` for Warehouse-v0 and Evade-v0: routing of settings and clear refusals."""

from __future__ import annotations

import pytest

import rtmr
from rtmr.core.validation import ConfigError
from rtmr.envs.evade import Evade
from rtmr.envs.warehouse import Warehouse


def test_make_builds_both_with_table_4_defaults():
    env, params = rtmr.make("Warehouse-v0")
    assert isinstance(env.env, Warehouse) and env.num_actions == 10
    assert int(params.env.horizon) == 500 and env.env.num_obstacles == 20
    assert (int(params.env.goal_move_min), int(params.env.goal_move_max)) == (10, 20)
    assert float(params.env.goal_move_prob) == 0.25
    assert (env.env.width, env.env.height) == (160, 160)
    env, params = rtmr.make("evade", delay=10)
    assert isinstance(env.env, Evade)
    assert params.delay.describe() == "fixed(10)"
    assert (int(params.env.goal_move_min), int(params.env.goal_move_max)) == (5, 10)
    assert (int(params.env.obstacle_move_min), int(params.env.obstacle_move_max)) == (5, 20)
    assert env.env.obstacle_size == 6.0


def test_overrides_are_routed():
    env, params = rtmr.make("Evade-v0", num_obstacles=5, view_size=24, horizon=100, plan_margin=0, plan_chunk=2)
    assert env.env.num_obstacles == 5 and env.env.view_size == 24 and env.plan_chunk == 2
    assert int(params.env.horizon) == 100 and int(params.env.plan_margin) == 0


def test_unknown_name_is_refused():
    with pytest.raises(ConfigError, match="unknown environment 'Warehouse-v9'.*Evade-v0.*Warehouse-v0"):
        rtmr.make("Warehouse-v9")


def test_unknown_field_is_refused():
    with pytest.raises(ConfigError, match="no setting blob_speed.*allowed:.*obstacle_move_prob"):
        rtmr.make("Evade-v0", blob_speed=2)


def test_out_of_range_value_is_refused():
    with pytest.raises(ConfigError, match=r"goal_move_prob=2\.0 is not allowed: goal_move_prob must be a number in \[0\.0, 1\.0\]"):
        rtmr.make("Warehouse-v0", goal_move_prob=2.0)
    with pytest.raises(ConfigError, match="num_obstacles"):
        rtmr.make("Warehouse-v0", num_obstacles=-3)
