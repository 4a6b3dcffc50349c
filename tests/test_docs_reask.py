"""The re-ask probe's R_e counting (docs/results/worlds/reask.py) agrees with the environment."""

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.agents import standins
from rtmr.agents.control import follow_plan_control
from rtmr.core.interface import STAY
from rtmr.eval.evaluate import evaluate
from rtmr.results.scripts import load_script

ROOT = pathlib.Path(__file__).resolve().parents[1]


def load_reask():
    return load_script(ROOT / "docs" / "results" / "worlds" / "reask.py", "reask")


def test_counting_another_r_e_changes_only_what_that_r_e_pays():
    reask = load_reask()
    env, params = rtmr.make("Warehouse-v2", delay=5, view_size=8, horizon=150)

    def follow(keys, states, observations):  # follows its plan (stands without one); the re-asks ask
        control = jax.vmap(follow_plan_control)(states.plan, states.env_state.agent)
        return jnp.where(states.plan.is_empty, STAY, control).astype(jnp.int32)

    act = standins.with_reasks(follow, env)
    gamma = 0.9
    counted = reask.recorded_returns(env, params, act, episodes=24, gamma=gamma, batch=12)
    evaluated = evaluate(env, params, act, episodes=24, batch=12, discount=gamma)["episodes"]
    today = counted[(1.0, 1.0, 4.0)]
    np.testing.assert_allclose(today, evaluated["discounted_return"], rtol=1e-5, atol=1e-6)
    # a bigger success reward pays γ^(T-1) more on each success, and nothing else changes
    bigger = counted[(1.0, 4.0, 4.0)]
    ends = np.array(evaluated["length"]) - 1
    success = np.array(evaluated["success"])
    assert success.any()
    np.testing.assert_allclose(bigger - today, 3.0 * success * gamma**ends, atol=1e-5)
    # without the refund, a collision keeps its progress: the collisions after an approach pay more,
    # and every other episode pays the same
    collision = np.array(evaluated["collision"]).astype(bool)
    kept = counted[(0.0, 1.0, 4.0)] - today
    np.testing.assert_allclose(kept[~collision], 0.0, atol=1e-6)
    assert (kept[collision] >= -1e-6).all() and (kept[collision] > 1e-3).any()
    assert set(counted) == set(reask.VARIANTS) and len(reask.VARIANTS) == 12


def test_the_pages_label_worlds_by_what_tells_them_apart_and_name_the_trained_r_e():
    reask = load_reask()
    r_e = {"collision_refund": 0.0, "success_reward": 1.0, "progress_weight": 4.0}
    results = [{"options": {"view_size": 4, "collision_refund": 0.0, "start_distance": 96}, "r_e": r_e},
               {"options": {"view_size": 4, "collision_refund": 0.0}, "r_e": r_e}]
    common, labels = reask.world_labels(results)
    assert common == "collision_refund=0.0 view_size=4"
    assert labels == ["`start_distance=96`", "the shared ones only"]
    assert reask.trained_r_e(results) == "collision_refund=0 success_reward=1 progress_weight=4"
    mixed = results + [{"options": {}, "r_e": dict(r_e, collision_refund=1.0)}]
    with pytest.raises(SystemExit, match="different R_e"):
        reask.trained_r_e(mixed)


def test_reasks_only_at_given_positions_are_added_there_and_nowhere_else():
    env, params = rtmr.make("Warehouse-v2", delay=5, view_size=8, horizon=150)

    def follow(keys, states, observations):  # follows its plan and never asks: every request is added
        control = jax.vmap(follow_plan_control)(states.plan, states.env_state.agent)
        return jnp.where(states.plan.is_empty, STAY, control).astype(jnp.int32)

    shape = (env.env.floor.roads.shape)
    plans = {}
    for name, only_at in (("anywhere", None), ("nowhere", np.zeros(shape, bool)), ("everywhere", np.ones(shape, bool))):
        act = standins.with_reasks(follow, env, only_at=only_at)
        plans[name] = evaluate(env, params, act, episodes=16, batch=16)["summary"]["plans_per_episode"]
    assert plans["nowhere"] == 0.0 and plans["anywhere"] > 0.0
    assert plans["everywhere"] == plans["anywhere"]


def test_the_probe_page_shows_collisions_while_waiting_and_says_where_h_asked():
    reask = load_reask()
    rates = {"success": 60.0, "collision": 30.0, "collision_waiting": 12.5, "timeout": 10.0, "plans": 2.0, "J": 1.0}
    result = {"options": {"view_size": 4}, "source": "results/x", "L": rates, "H": dict(rates, collision_waiting=20.0),
              "J_diff": {"mean": 0.01, "half_width": 0.02},
              "H_parts": {"1 Freeze collides >= 20 %": True, "4 freeze times out <= 5 %": False}}
    anywhere = reask.page([result], 2048, "", reask.RULE)
    assert "| 60.0 / 30.0 (12.5) / 10.0 % |" in anywhere and "| 60.0 / 30.0 (20.0) / 10.0 % |" in anywhere
    assert "out of every robot's way" not in anywhere and "| yes | no |" in anywhere
    refuges = reask.page([result], 2048, " --refuges", "Another rule", refuges=True)
    assert "out of every robot's way" in refuges and '"Another rule"' in refuges and "--refuges" in refuges
