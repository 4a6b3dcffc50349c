"""The gridworld planner f: paths that avoid walls and obstacles as they were at request time."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.sparse.csgraph

import rtmr
from rtmr.core.interface import STAY
from rtmr.envs.evade import Evade
from rtmr.envs.warehouse.layout import road_graph
from rtmr.testing import rollout
from rtmr.testing.gridworld import QUIET, ROOM, place

ENVS = ["warehouse", "evade"]


@pytest.fixture(params=ENVS)
def env_params(request, warehouse, evade):
    return {"warehouse": warehouse, "evade": evade}[request.param]


def _mid_episode_states(env, params, b=48, steps=30):
    """States after some steps of standing still, so obstacles and goal have moved."""
    traj = rollout(env, params, lambda key, ts: jnp.int32(STAY), jax.random.key(5), num_envs=b, num_steps=steps)
    return jax.tree.map(lambda x: x[-1], traj.step.state)


def check_plan(env, params, state, plan, grid=None):
    """Assert that ``plan`` is a valid shortest path for ``state``; returns whether it reached.

    ``grid``: ``env.plan_grid(state, params)`` when already computed.
    """
    count = int(plan.count)
    wp = np.asarray(plan.waypoints)[:count].astype(int)
    agent = np.asarray(state.agent)
    goal = np.asarray(state.goal.position)
    obstacles = np.asarray(state.obstacles.position)
    margin = int(params.plan_margin)
    assert count < env.plan_capacity, "a realistic plan must not be downsampled"
    assert (wp[0] == agent).all()
    steps = np.abs(np.diff(wp, axis=0))
    assert ((steps.sum(-1) == 2) & (steps.max(-1) == 2)).all(), "one agent move between waypoints"
    if grid is None:
        grid = jax.jit(env.plan_grid)(state, params)
    free, start, goal_node = jax.device_get(grid)
    # every waypoint after the start is clear of walls and of the grown obstacles at request time
    rest = wp[1:]
    assert env.agent_free_np[rest[:, 1], rest[:, 0]].all(), "plan through a wall"
    d = np.abs(rest[:, None, :] - obstacles[None, :, :])  # [P, K, 2]
    if env.obstacle_kind == "box":
        hit = (d < 2 + env.obstacle_size + margin).all(-1)
    else:
        hit = (np.maximum(d - 2, 0) ** 2).sum(-1) < (env.obstacle_size + margin) ** 2
    is_goal_node = (rest // env.plan_resolution == goal_node).all(-1)
    assert not (hit.any(-1) & ~is_goal_node).any(), "plan through an obstacle as it was at request time"
    # shortest: the length equals a breadth-first search over the same grid (scipy)
    free = free.copy()
    free[start[1], start[0]] = True  # the planner treats the start as free
    index, nodes, graph = road_graph(free)
    dist = scipy.sparse.csgraph.shortest_path(graph, unweighted=True, indices=[index[start[1], start[0]]])[0]
    g = index[goal_node[1], goal_node[0]]
    reached = not bool(plan.partial)
    if reached:
        assert np.isfinite(dist[g]) and count - 1 == int(dist[g])
        assert (np.abs(wp[-1] - goal) < 4).all(), "the plan ends where the agent touches the goal"
    else:
        assert not np.isfinite(dist[g])
    return reached


def test_plans_avoid_walls_and_obstacles_and_are_shortest(env_params):
    env, params = env_params
    states = _mid_episode_states(env, params)
    plans, grids = jax.device_get(
        jax.jit(jax.vmap(lambda s: (env.plan(s, params), env.plan_grid(s, params))))(states)
    )
    states = jax.device_get(states)
    reached = []
    for i in range(plans.count.shape[0]):
        pick = lambda tree, i=i: jax.tree.map(lambda x: x[i], tree)  # noqa: E731
        reached.append(check_plan(env, params, pick(states), pick(plans), pick(grids)))
    assert np.mean(reached) > 0.5


def test_plan_goes_around_a_wall_block():
    env = Evade(layout=ROOM, num_obstacles=1)
    params = env.default_params(**QUIET)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(8, 20), goal=(32, 20),
                  obstacles=state.obstacles.replace(position=jnp.array([[20, 34]], jnp.int32)))
    plan = jax.jit(env.plan)(state, params)
    assert check_plan(env, params, state, plan)
    wp = np.asarray(plan.waypoints)[: int(plan.count)]
    # the block covers x, y in [16, 24): the path must leave y = 20 to pass it
    assert (np.abs(wp[:, 1] - 20) >= 6).any()


def test_delivered_plan_is_computed_from_the_state_at_request_time():
    env, params = rtmr.make("Evade-v0", delay=6)
    n = env.n_control
    step = jax.jit(env.step)
    ts = env.reset(jax.random.key(2), params)
    ts = step(jax.random.key(3), ts.state, jnp.int32(STAY + n), params)  # request
    request_state = ts.state.request_state
    for t in range(6):
        assert int(ts.state.plan.count) == 0
        ts = step(jax.random.key(10 + t), ts.state, jnp.int32(STAY), params)
    assert int(ts.state.plan.count) > 0
    expected = jax.jit(env.env.plan)(request_state, params.env)
    np.testing.assert_array_equal(np.asarray(ts.state.plan.waypoints), np.asarray(expected.waypoints))
    check_plan(env.env, params.env, request_state, ts.state.plan)
    # the blobs have moved since: the plan is the stale one, not one for the current state
    assert not np.array_equal(np.asarray(request_state.obstacles.position),
                              np.asarray(ts.state.env_state.obstacles.position))
