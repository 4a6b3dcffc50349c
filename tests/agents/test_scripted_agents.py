"""Scripted policies: the random one, and the heuristic that requests, waits and follows."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.agents.measure import policy_fn
from rtmr.core.vector import run_first_episodes
from rtmr.agents.scripted import heuristic_policy, random_policy
from rtmr.core.interface import STAY


def test_random_policy_covers_the_joint_actions():
    actions = jax.vmap(lambda k: random_policy(k, 10))(jax.random.split(jax.random.key(0), 2000))
    assert set(np.unique(actions).tolist()) == set(range(10))
    rare = jax.vmap(lambda k: random_policy(k, 10, request_prob=0.1))(jax.random.split(jax.random.key(1), 5000))
    assert 0.07 < float(jnp.mean(rare >= 5)) < 0.13


def test_heuristic_requests_waits_then_follows():
    env, params = rtmr.make("Warehouse-v0", delay=3)
    n = env.n_control
    step = jax.jit(env.step)
    act = jax.jit(heuristic_policy)
    ts = env.reset(jax.random.key(0), params)
    first = int(act(jax.random.key(0), ts.state))
    assert first == STAY + n, "no plan: request (and stay, there is nothing to follow)"
    ts = step(jax.random.key(1), ts.state, jnp.int32(first), params)
    for t in range(3):
        assert int(ts.state.wait) > 0
        assert int(act(jax.random.key(0), ts.state)) == STAY, "wait while the plan is computed"
        ts = step(jax.random.key(2 + t), ts.state, jnp.int32(STAY), params)
    assert int(ts.state.wait) == 0 and int(ts.state.plan.count) > 1
    a = int(act(jax.random.key(0), ts.state))
    assert a < n and a != STAY, "follow the fresh plan without requesting"
    before = np.asarray(ts.state.env_state.agent)
    ts = step(jax.random.key(9), ts.state, jnp.int32(a), params)
    wp = np.asarray(ts.state.plan.waypoints)
    np.testing.assert_array_equal(np.asarray(ts.state.env_state.agent), wp[1])
    assert not np.array_equal(before, wp[1])


def test_heuristic_beats_random_at_delay_2():
    env, params = rtmr.make("Warehouse-v0", delay=2, horizon=250)  # heuristic episodes last ~60 steps
    b = 48
    rand, heur = policy_fn("random", env), policy_fn("heuristic", env)

    def both(keys, states, obs):  # first half random, second half heuristic: one compilation
        return jnp.where(jnp.arange(2 * b) < b, rand(keys, states, obs), heur(keys, states, obs))

    act = lambda key, states, obs: both(jax.random.split(key, 2 * b), states, obs)  # noqa: E731
    out = jax.device_get(jax.jit(lambda k: run_first_episodes(env, act, k, params, 2 * b, 250))(jax.random.key(0)))
    assert out["done"].all()
    random_success, heuristic_success = out["success"][:b].mean(), out["success"][b:].mean()
    assert heuristic_success >= random_success + 0.2
    assert 1.0 <= out["plans_requested"][b:].mean() <= 20


def test_stay_measures_how_often_a_waiting_agent_is_hit():
    from rtmr.agents.measure import measure
    from rtmr.core.validation import ConfigError

    quiet = measure(env="warehouse", policy="stay", episodes=32, delay=20, horizon=20, options=("num_obstacles=0",))
    assert quiet["collision"] == 0.0 and quiet["timeout"] == 1.0 and quiet["length"] == 20.0
    assert quiet["plans_requested"] == 0.0 and quiet["options"] == {"num_obstacles": 0}
    # 20 robots on the open floor: some agents standing where they start are reached within 100 steps
    busy = measure(env="warehouse", policy="stay", episodes=128, delay=20, horizon=100, options=("robot_routes='floor'",))
    assert 0.05 < busy["collision"] < 1.0 and busy["success"] == 0.0
    with pytest.raises(ConfigError, match="policy='dance'"):
        measure(env="warehouse", policy="dance", episodes=4)
