"""Glide's planner f, ``mppi``: plans from the request-time state towards the goal, round disks
where the constant-velocity model puts them, the same plan for the same state, and work that
grows with samples × horizon × iterations."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.core.validation import ConfigError
from rtmr.envs.glide import MPPI, Drift, Glide
from rtmr.envs.glide.planners import predicted
from rtmr.testing.glide import QUIET, place, still

CONTACT = 2.0 + 6.0  # agent radius + disk radius


@pytest.fixture(scope="module")
def world():
    env = Glide(num_obstacles=1)
    params = env.default_params(**QUIET)
    start = place(env.init(jax.random.key(0), params), agent=(40.0, 80.0), velocity=(0.0, 0.0), goal=(100.0, 80.0),
                  disks=[(140.0, 20.0)])
    return env, params, start, jax.jit(env.plan)


def waypoints(plan) -> np.ndarray:
    return np.asarray(plan.waypoints)[: int(plan.count)]


def test_in_an_open_world_the_plan_starts_at_the_agent_and_heads_for_the_goal(world):
    env, params, start, plan_fn = world
    plan = plan_fn(start, params)
    w = waypoints(plan)
    goal = np.asarray(start.goal.position)
    assert int(plan.count) == env.plan_horizon + 1 and bool(plan.partial)  # 60 units: not within 20 steps from rest
    np.testing.assert_array_equal(w[0], np.asarray(start.agent))
    assert np.linalg.norm(w[-1] - goal) < np.linalg.norm(w[0] - goal) - 30.0
    assert np.linalg.norm(np.diff(w, axis=0), axis=-1).max() <= float(params.max_speed) + 1e-5, "faster than the agent"
    assert (np.asarray(plan.waypoints)[int(plan.count):] == 0).all()
    near = plan_fn(place(start, goal=(64.0, 80.0)), params)  # 24 units: within reach
    w = waypoints(near)
    assert not bool(near.partial) and int(near.count) < env.plan_horizon + 1
    assert np.linalg.norm(w[-1] - [64.0, 80.0]) < 4.0 <= np.linalg.norm(w[-2] - [64.0, 80.0])  # ends on arrival


def test_the_plan_goes_round_a_disk_between_the_agent_and_the_goal(world):
    env, params, start, plan_fn = world
    state = place(start, agent=(40.0, 80.0), goal=(80.0, 80.0), disks=[(62.0, 80.0)])
    w = waypoints(plan_fn(state, params))
    along = np.linspace(w[:-1], w[1:], 5, axis=1).reshape(-1, 2)  # points on every segment
    assert np.linalg.norm(along - [62.0, 80.0], axis=-1).min() >= CONTACT + float(params.plan_margin) - 1e-3
    assert np.linalg.norm(w[-1] - [80.0, 80.0]) < 40.0 - 15.0


def test_the_plan_keeps_clear_of_where_a_moving_disk_is_predicted_to_be(world):
    env, params, start, plan_fn = world
    # a disk crossing the straight line: down at 1 unit/step from (66, 60), where the agent gets at about step 16
    crossing = Drift(position=jnp.float32([[66.0, 60.0]]), heading=jnp.float32([[0.0, 1.0]]),
                     remaining=jnp.int32([40]))
    state = place(start, disks=crossing)
    disks, _ = jax.device_get(predicted(env.arena, state, params, env.plan_horizon))  # [H, 1, 2]
    np.testing.assert_allclose(disks[:, 0], np.stack([np.full(20, 66.0), 60.0 + np.arange(1, 21)], -1))
    w = waypoints(plan_fn(state, params))
    gaps = np.linalg.norm(w[1:] - disks[: len(w) - 1, 0], axis=-1)
    assert gaps.min() >= CONTACT + float(params.plan_margin) - 1e-3, "the plan runs into the predicted disk"
    straight = waypoints(plan_fn(place(start, disks=still([[66.0, 60.0]])), params))  # the same disk idle
    straight_gaps = np.linalg.norm(straight[1:] - disks[: len(straight) - 1, 0], axis=-1)
    assert straight_gaps.min() < CONTACT, "the disk moving is what the plan avoided"


def test_the_same_state_gives_the_same_plan_and_a_batch_gives_the_single_plans(world):
    env, params, start, plan_fn = world
    states = jax.vmap(env.init, in_axes=(0, None))(jax.random.split(jax.random.key(3), 4), params)
    batch = jax.jit(jax.vmap(env.plan, in_axes=(0, None)))(states, params)
    for i in range(4):
        one = jax.tree.map(lambda x: x[i], states)
        a, b = plan_fn(one, params), jax.jit(env.plan)(one, params)  # a second compilation
        c = jax.tree.map(lambda x: x[i], batch)
        for x, y, z in zip(jax.tree.leaves(a), jax.tree.leaves(b), jax.tree.leaves(c)):
            np.testing.assert_array_equal(x, y)
            np.testing.assert_array_equal(x, z)
    # its randomness comes from the state's seed and step (round a disk, where the samples matter)
    blocked = place(start, goal=(80.0, 80.0), disks=[(62.0, 80.0)])
    now, later = plan_fn(blocked, params), plan_fn(blocked.replace(t=blocked.t + 1), params)
    assert not np.array_equal(np.asarray(later.waypoints), np.asarray(now.waypoints))


def test_work_is_samples_times_horizon_times_iterations_and_becomes_a_fixed_delay():
    from rtmr.analysis.latency import delays_of, measure, sample_states

    env, params = rtmr.make("Glide-v0")
    assert env.planner.name == "mppi" and "mppi" in rtmr.registry.planner_names()
    state = env.env.init(jax.random.key(0), params.env)
    assert int(env.planner.work(env.env, state, params.env)) == 256 * 20 * 3
    assert int(MPPI(samples=512).work(env.env, state, params.env)) == 2 * 256 * 20 * 3
    assert int(MPPI(samples=64, horizon=10, iterations=2).work(env.env, state, params.env)) == 64 * 10 * 2
    larger, larger_params = rtmr.make("Glide-v0", plan_samples=512, plan_horizon=40, plan_iterations=6)
    assert int(larger.planner.work(larger.env, state, larger_params.env)) == 512 * 40 * 6
    cost = measure(env, params, sample_states(env, params, 3, max_steps=5), by="work")
    assert (cost == 256 * 20 * 3).all()
    assert set(delays_of(cost, step_ms=50.0, ms_per_work=2.6 / 15360).tolist()) == {1}


def test_mppi_serves_only_glide_and_a_plan_must_fit_the_capacity():
    with pytest.raises(ConfigError, match="planner='mppi' is not allowed on Warehouse"):
        rtmr.make("Warehouse-v2", planner="mppi", view_size=8)
    with pytest.raises(ConfigError, match="planner='bfs' is not allowed on Glide"):
        rtmr.make("Glide-v0", planner="bfs")
    with pytest.raises(ConfigError, match="^horizon=64 is not allowed on Glide"):
        rtmr.make("Glide-v0", planner=MPPI(horizon=64), plan_capacity=32)
    with pytest.raises(ConfigError, match="^samples=0 is not allowed"):
        MPPI(samples=0)


def test_under_the_wrapper_a_delivered_plan_starts_where_the_agent_was_when_it_asked():
    from rtmr.core.interface import RIGHT

    env, params = rtmr.make("Glide-v0", delay=3, num_obstacles=2, **QUIET)
    step = jax.jit(env.step)
    ts = env.reset(jax.random.key(0), params)
    asked_at = np.asarray(ts.state.env_state.agent)
    ts = step(jax.random.key(1), ts.state, jnp.int32(RIGHT + env.n_control), params)  # move right and ask
    for t in range(3):
        assert int(ts.state.plan.count) == 0
        ts = step(jax.random.key(2 + t), ts.state, jnp.int32(RIGHT), params)
    plan = ts.state.plan
    assert int(plan.count) > 0 and int(ts.state.plans_delivered) == 1
    np.testing.assert_array_equal(np.asarray(plan.waypoints[0]), asked_at)  # stale: planned from the request
    assert np.linalg.norm(np.asarray(ts.state.env_state.agent) - asked_at) > 2.0  # the agent has moved on since
