"""The egocentric observation: channel order, exact pixel contents, previous obstacles, plan line."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rtmr
from rtmr.core import raster
from rtmr.core.interface import STAY
from rtmr.envs.evade import Evade
from rtmr.envs.gridworld import observation as ob
from rtmr.envs.gridworld.observation import GOAL, OBSTACLES, PLAN, PREVIOUS_OBSTACLES, WALLS
from rtmr.envs.warehouse import Warehouse
from rtmr.testing.gridworld import CORRIDOR, QUIET, place, robots

N = 32


@pytest.fixture(scope="module")
def corridor():
    env = Warehouse(layout=CORRIDOR, stations=((6, 4), (42, 4)), num_obstacles=1)
    params = env.default_params(**QUIET)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(24, 4), goal=(30, 6), obstacles=robots([(20, 5)], [0], [3]))
    return env, params, state


def test_channels_in_order_with_exact_contents(corridor):
    env, params, state = corridor
    obs = np.asarray(jax.jit(env.observe)(state, params))
    assert obs.shape == (N, N, 5) and obs.dtype == np.uint8
    # view origin = agent - 32 = (-8, -28); pixel (r, c) covers x in [-8 + 2c, -6 + 2c)
    # walls: the corridor's cells, outside the world reads as wall
    cells = np.pad(env.walls, 64, constant_values=True)
    expect = cells[64 - 14 : 64 - 14 + N, 64 - 4 : 64 - 4 + N]
    np.testing.assert_array_equal(obs[:, :, WALLS], expect.astype(np.uint8) * 255)
    # goal square [28, 32) x [4, 8): columns 18, 19, rows 16, 17
    goal = np.zeros((N, N), np.uint8)
    goal[16:18, 18:20] = 255
    np.testing.assert_array_equal(obs[:, :, GOAL], goal)
    # robot square [18, 22) x [3, 7): columns 13, 14; rows 15 (half), 16, 17 (half)
    robot = np.zeros((N, N), np.uint8)
    robot[15, 13:15] = 128
    robot[16, 13:15] = 255
    robot[17, 13:15] = 128
    np.testing.assert_array_equal(obs[:, :, OBSTACLES], robot)
    np.testing.assert_array_equal(obs[:, :, PREVIOUS_OBSTACLES], robot)  # at reset: the same
    assert not obs[:, :, PLAN].any()  # no plan yet


def test_goal_at_the_agent_fills_the_four_central_pixels(corridor):
    env, params, state = corridor
    obs = np.asarray(jax.jit(env.observe)(place(state, goal=(24, 4)), params))
    expect = np.zeros((N, N), np.uint8)
    expect[N // 2 - 1 : N // 2 + 1, N // 2 - 1 : N // 2 + 1] = 255
    np.testing.assert_array_equal(obs[:, :, GOAL], expect)


def test_goal_outside_the_view_is_not_drawn():
    env = Evade(num_obstacles=1)
    params = env.default_params(**QUIET)
    state = place(env.init(jax.random.key(0), params), agent=(40, 40), goal=(40 + 34, 40))
    assert not np.asarray(jax.jit(env.observe)(state, params))[:, :, GOAL].any()
    state = place(state, goal=(40 + 33, 40))  # its left unit column is inside the view
    assert np.asarray(jax.jit(env.observe)(state, params))[:, :, GOAL].any()


def test_box_coverage_matches_the_core_rasteriser():
    key = jax.random.key(0)
    centers = jax.random.randint(key, (20, 2), -10, 80)
    origin = jnp.array([6, -4], jnp.int32)
    mine = ob.box_coverage(centers, 2.0, origin, N)
    # each box as the core draws it; their union is the sum clipped at 1
    single = [ob.box_coverage(centers[i : i + 1], 2.0, origin, N) for i in range(20)]
    np.testing.assert_allclose(np.asarray(mine), np.minimum(np.sum(single, axis=0), 1.0), atol=1e-6)
    for i in range(20):
        ref = raster.boxes(centers[i : i + 1].astype(jnp.float32), 2.0, jnp.ones(1, bool),
                           origin.astype(jnp.float32), 2.0, N)
        np.testing.assert_allclose(np.asarray(single[i]), np.asarray(ref), atol=1e-6)


def test_disk_coverage_is_the_exact_area():
    stamp = ob.disk_stamp(6.0)
    origin = jnp.array([10, 20], jnp.int32)
    for centre, whole in [((30, 40), True), ((31, 40), True), ((30, 41), True), ((17, 23), False), ((80, 45), False)]:
        c = jnp.array([centre], jnp.int32)
        got = np.asarray(ob.stamp_coverage(c, stamp, origin, N))
        ref = np.asarray(raster.disks(c.astype(jnp.float32), 6.0, jnp.ones(1, bool), origin.astype(jnp.float32),
                                      2.0, N, samples=32))
        assert np.abs(got - ref).max() < 0.01
        if whole:  # inside the view: the drawn area (4 units² per pixel) is the disk's
            assert got.sum() * 4 == pytest.approx(np.pi * 36, rel=1e-3)


def test_previous_obstacles_channel_is_the_last_steps_obstacles(evade):
    env, params = evade
    b, steps = 16, 40
    init = jax.vmap(env.init, in_axes=(0, None))
    transition = jax.vmap(env.transition, in_axes=(0, 0, 0, None))
    observe = jax.vmap(env.observe, in_axes=(0, None))

    def run(key):
        states = init(jax.random.split(key, b), params)

        def body(states, k):
            k_act, k_step = jax.random.split(k)
            # half the batch stands still, half moves at random
            act = jnp.where(jnp.arange(b) < b // 2, STAY, jax.random.randint(k_act, (b,), 0, 5))
            new = transition(jax.random.split(k_step, b), states, act, params).state
            moved_view = jax.vmap(lambda s, p: env.draw_obstacles(p, env.view_origin(s.agent)))(new, states.obstacles.position)
            return new, (observe(states, params), observe(new, params), moved_view)

        return jax.lax.scan(body, states, jax.random.split(key, steps))[1]

    before, after, redrawn = jax.device_get(jax.jit(run)(jax.random.key(9)))
    still = slice(0, b // 2)
    np.testing.assert_array_equal(after[:, still, :, :, PREVIOUS_OBSTACLES], before[:, still, :, :, OBSTACLES])
    np.testing.assert_array_equal(after[..., PREVIOUS_OBSTACLES], np.round(np.clip(redrawn, 0, 1) * 255).astype(np.uint8))
    assert (after[..., OBSTACLES] != after[..., PREVIOUS_OBSTACLES]).any()


def _four_connected(mask: np.ndarray) -> bool:
    import scipy.ndimage

    _, count = scipy.ndimage.label(mask)  # default structure: 4-connectivity
    return count == 1


def test_plan_is_drawn_as_a_continuous_line():
    env, params = rtmr.make("Warehouse-v0", delay=1)
    step = jax.jit(env.step)
    ts = env.reset(jax.random.key(4), params)
    ts = step(jax.random.key(5), ts.state, jnp.int32(STAY + env.n_control), params)
    ts = step(jax.random.key(6), ts.state, jnp.int32(STAY), params)
    plan = ts.state.plan
    assert int(plan.count) > 1
    line = np.asarray(ts.observation.base)[:, :, PLAN] > 0
    assert _four_connected(line)
    origin = np.asarray(ts.state.env_state.agent) - 32
    wp = np.asarray(plan.waypoints)[: int(plan.count)]
    pix = np.floor((wp - origin) / 2).astype(int)
    inside = ((pix >= 0) & (pix < N)).all(-1)
    assert line[pix[inside, 1], pix[inside, 0]].all()
    assert line.sum() == inside.sum()  # one pixel per waypoint in view: adjacent waypoints, no gaps
    # the same image as the core's polyline through the waypoints
    ref = raster.polyline(plan.waypoints, plan.count, jnp.asarray(origin, jnp.float32), 2.0, N, 2)
    np.testing.assert_array_equal(line, np.asarray(ref) > 0)


def test_plan_ahead_keeps_the_path_from_the_waypoint_nearest_the_agent():
    from rtmr.core.planner import Plan
    from rtmr.envs.gridworld.env import plan_ahead

    points = jnp.array([[0, 0], [2, 0], [4, 0], [6, 0], [8, 0], [0, 0]], jnp.float32)  # last row: padding
    plan = Plan(waypoints=points, count=jnp.int32(5), partial=jnp.bool_(False))
    ahead = plan_ahead(plan, jnp.array([4, 1], jnp.int32))
    assert int(ahead.count) == 3
    np.testing.assert_array_equal(np.asarray(ahead.waypoints[:3]), [[4, 0], [6, 0], [8, 0]])
    empty = plan_ahead(plan.replace(count=jnp.int32(0)), jnp.array([4, 1], jnp.int32))
    assert int(empty.count) == 0


@pytest.mark.parametrize("cls", [Warehouse, Evade])
def test_the_ahead_plan_view_draws_only_the_path_still_to_go(cls):
    line_env, ahead_env = cls(), cls(plan_view="ahead")
    params = line_env.default_params()
    state = line_env.init(jax.random.key(3), params)
    plan = line_env.plan(state, params)
    assert int(plan.count) > 12
    # Stand on the plan's 8th waypoint: the line shows the 7 behind too, the ahead view does not.
    moved = state.replace(agent=plan.waypoints[7].astype(jnp.int32))
    line = np.asarray(line_env.draw(moved, plan, params))[..., PLAN] > 0
    ahead = np.asarray(ahead_env.draw(moved, plan, params))[..., PLAN] > 0
    assert ahead.sum() > 0 and np.all(line[ahead])  # a part of the same line ...
    assert line.sum() - ahead.sum() == 7  # ... less the waypoints behind the agent
    # At the plan's start both views are the same picture.
    np.testing.assert_array_equal(np.asarray(line_env.draw(state, plan, params)),
                                  np.asarray(ahead_env.draw(state, plan, params)))
    with pytest.raises(rtmr.core.validation.ConfigError, match="plan_view"):
        cls(plan_view="dotted")
