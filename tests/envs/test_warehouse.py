"""Warehouse: the floor, scripted trajectories on a corridor, robot invariants over random play."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from rtmr.core.interface import DOWN, LEFT, RIGHT, UP
from rtmr.core.validation import ConfigError
from rtmr.envs.gridworld import geometry
from rtmr.envs.warehouse import Warehouse
from rtmr.envs.warehouse import layout as floor_lib
from rtmr.testing import rollout, scripted
from rtmr.testing.gridworld import CORRIDOR, QUIET, place, robots, stay


def corridor_env(num_obstacles: int = 1) -> Warehouse:
    return Warehouse(layout=CORRIDOR, stations=((6, 4), (42, 4)), num_obstacles=num_obstacles)


def test_default_floor_is_a_regular_warehouse():
    floor = floor_lib.default_floor()
    assert floor.walls.shape == (80, 80)
    # boundary walls all round, and 15 shelf blocks inside
    assert floor.walls[0].all() and floor.walls[-1].all() and floor.walls[:, 0].all() and floor.walls[:, -1].all()
    import scipy.ndimage

    _, blocks = scipy.ndimage.label(floor.walls[1:-1, 1:-1])
    assert blocks == 15
    robot_free = geometry.footprint_free(geometry.unit_walls(floor.walls), geometry.box_footprint(2))
    assert not (floor.roads & ~robot_free).any(), "lanes must never put a robot into a shelf"
    assert len(floor.stations) == 62
    assert floor.roads[floor.stations[:, 1], floor.stations[:, 0]].all()
    # the lane network is connected
    import scipy.sparse.csgraph

    _, _, graph = floor_lib.road_graph(floor.roads)
    assert scipy.sparse.csgraph.connected_components(graph)[0] == 1


def test_agent_stops_at_walls():
    env = corridor_env(num_obstacles=0)
    params = env.default_params(**QUIET)
    state = place(env.init(jax.random.key(0), params), agent=(4, 4), goal=(44, 6))
    trs = scripted(env, params, state, [LEFT, UP, RIGHT, DOWN, DOWN, RIGHT])
    path = [tuple(np.asarray(tr.state.agent)) for tr in trs]
    assert path == [(4, 4), (4, 4), (6, 4), (6, 6), (6, 6), (8, 6)]
    assert not any(bool(tr.terminated) for tr in trs)


def test_robot_reaching_the_agent_is_a_collision():
    env = corridor_env()
    params = env.default_params(**QUIET)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(24, 4), goal=(44, 6), obstacles=robots([(6, 4)], [1], [RIGHT]))
    trs = scripted(env, params, state, stay(40))
    # the robot drives right 1 unit per step and first overlaps the agent at x = 21
    assert len(trs) == 15
    last = trs[-1]
    assert bool(last.terminated) and not bool(last.truncated)
    assert np.asarray(last.state.obstacles.position).tolist() == [[21, 4]]
    m = env.metrics(last.state)
    assert float(m["collision"]) == 1.0 and float(m["success"]) == 0.0 and float(m["timeout"]) == 0.0
    assert float(last.reward) == pytest.approx(-1.0)
    assert float(m["length"]) == 15.0


def test_touching_the_goal_is_a_success():
    env = corridor_env(num_obstacles=0)
    params = env.default_params(**QUIET)
    state = place(env.init(jax.random.key(0), params), agent=(10, 4), goal=(20, 4))
    trs = scripted(env, params, state, [RIGHT] * 10)
    assert len(trs) == 4  # agent at 18: |20 - 18| < 4
    m = env.metrics(trs[-1].state)
    assert float(m["success"]) == 1.0 and float(m["collision"]) == 0.0
    assert float(trs[-1].reward) == pytest.approx(1.0)
    assert float(m["return"]) == pytest.approx(1.0)


def test_goal_and_collision_on_the_same_step_is_a_collision():
    env = corridor_env()
    params = env.default_params(**QUIET)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(10, 4), goal=(20, 4), obstacles=robots([(25, 4)], [0], [LEFT]))
    trs = scripted(env, params, state, [RIGHT] * 10)
    assert len(trs) == 4
    m = env.metrics(trs[-1].state)
    assert float(m["collision"]) == 1.0 and float(m["success"]) == 0.0
    assert float(trs[-1].reward) == pytest.approx(-1.0)


def test_episode_is_truncated_at_the_horizon():
    env = corridor_env(num_obstacles=0)
    params = env.default_params(**QUIET)
    assert int(params.horizon) == 500
    state = place(env.init(jax.random.key(0), params), agent=(4, 4), goal=(44, 6))
    trs = scripted(env, params, state, stay(600))
    assert len(trs) == 500
    assert all(not bool(tr.truncated) for tr in trs[:-1])
    last = trs[-1]
    assert bool(last.truncated) and not bool(last.terminated)
    m = env.metrics(last.state)
    assert float(m["timeout"]) == 1.0 and float(m["success"]) == 0.0 and float(m["collision"]) == 0.0


def test_robot_picks_a_new_station_on_arrival_and_keeps_moving():
    env = corridor_env()
    params = env.default_params(**QUIET)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(24, 6), goal=(44, 6), obstacles=robots([(40, 4)], [1], [RIGHT]))
    obstacles = state.obstacles
    move = jax.jit(env.move_obstacles)
    xs = []
    for i in range(6):
        obstacles = move(jax.random.key(i), obstacles, params)
        xs.append(int(obstacles.position[0, 0]))
    # reaches station 1 (x = 42) after 2 steps, then turns back towards station 0 at once
    assert xs == [41, 42, 41, 40, 39, 38]
    assert int(obstacles.destination[0]) == 0


@pytest.mark.parametrize("routes", ["lanes", "floor", "narrow"])
def test_robots_stay_on_their_roads_and_move_one_unit_every_step(routes, warehouse):
    env = {"lanes": warehouse[0], "floor": Warehouse(robot_routes="floor"),
           "narrow": Warehouse(robot_routes="floor", aisle_width=8)}[routes]
    params = env.default_params()
    move = jax.jit(jax.vmap(env.move_obstacles, in_axes=(0, 0, None)))
    init = jax.jit(jax.vmap(env.init, in_axes=(0, None)))
    b = 16
    obstacles = init(jax.random.split(jax.random.key(1), b), params).obstacles
    roads = env.floor.roads
    robot_free = geometry.footprint_free(geometry.unit_walls(env.walls), geometry.box_footprint(2))
    arrivals = 0
    lanes = floor_lib.default_floor().roads
    visited = np.zeros_like(roads)
    for t in range(400):
        new = move(jax.random.split(jax.random.key(100 + t), b), obstacles, params)
        p = np.asarray(new.position)
        assert roads[p[..., 1], p[..., 0]].all(), "a robot left the lanes"
        assert robot_free[p[..., 1], p[..., 0]].all(), "a robot entered a shelf"
        step = np.abs(p - np.asarray(obstacles.position)).sum(-1)
        assert (step == 1).all(), "robots move continuously, 1 unit per step"
        arrivals += int((np.asarray(new.destination) != np.asarray(obstacles.destination)).sum())
        visited[p[..., 1], p[..., 0]] = True
        obstacles = new
    assert arrivals > 0
    off_lanes = (visited & ~lanes).sum() / visited.sum()
    if routes == "lanes":
        assert off_lanes == 0
    elif routes == "floor":  # they drive all over the floor, into what is out of every robot's way on the lanes floor
        assert off_lanes > 0.5, off_lanes
        assert (visited & floor_lib.out_of_the_way(floor_lib.default_floor())).sum() > 500


def test_the_lanes_leave_safe_floor_beside_them_and_the_open_floor_none():
    lanes, open_floor = floor_lib.default_floor(), floor_lib.open_floor()
    assert (open_floor.walls == lanes.walls).all()
    agent = geometry.footprint_free(geometry.unit_walls(lanes.walls), geometry.box_footprint(2))
    safe = floor_lib.out_of_the_way(lanes)
    assert 0.4 < safe.sum() / agent.sum() < 0.5
    assert not floor_lib.out_of_the_way(open_floor).any()
    # a safe position is at least 4 units from every lane position (overlap is strict), a touched one closer
    ys, xs = np.nonzero(lanes.roads)
    # on a lane, in a wall, on another lane, 5 units left of the lane x = 10, then 3 and 4 units right of it
    points = [(10, 60), (3, 3), (40, 100), (5, 40), (13, 40), (14, 40)]
    assert [bool(safe[y, x]) for x, y in points] == [False, False, False, True, False, True]
    for x, y in points:
        near = (np.maximum(np.abs(xs - x), np.abs(ys - y)) < 4).any()
        assert bool(safe[y, x]) == (bool(agent[y, x]) and not near)
    # the open floor's robots may stand wherever they fit, stations on the 8-unit lattice
    robot = geometry.footprint_free(geometry.unit_walls(lanes.walls), geometry.box_footprint(2))
    assert (open_floor.roads == robot).all()
    assert (open_floor.stations % 8 == 0).all() and len(open_floor.stations) > 200
    with pytest.raises(ConfigError, match="robot_routes"):
        Warehouse(robot_routes="aisles")


@pytest.mark.parametrize("aisle", [16, 14, 12, 10, 8])
def test_narrower_aisles_keep_the_shelf_blocks_and_leave_less_floor(aisle):
    import scipy.ndimage

    m = floor_lib.shelf_measures(aisle)
    assert m["left"] + 6 * m["aisle_v"] + 5 * m["shelf_w"] + m["right"] == 160
    assert m["top"] + 4 * m["aisle_h"] + 3 * m["shelf_h"] + m["bottom"] == 160
    assert (m["aisle_v"], m["aisle_h"]) == (aisle, aisle + 2)
    floor = floor_lib.open_floor(aisle)
    inner = floor.walls[m["top"] // 2 : 80 - m["bottom"] // 2, m["left"] // 2 : 80 - m["right"] // 2]
    assert not inner[0].any() and not inner[:, 0].any(), "the boundary wall's inner edge is an aisle"
    _, blocks = scipy.ndimage.label(inner)
    assert blocks == 15
    # across a shelf row, the free runs between the blocks are the vertical aisles, A units wide
    row = floor.walls[(m["top"] + m["aisle_h"] + m["shelf_h"] // 2) // 2]
    labels, n = scipy.ndimage.label(~row)
    runs = np.bincount(labels)[1:]
    assert (2 * runs == aisle).all() and len(runs) == 6
    # a robot and the agent fit side by side in the narrowest aisle: robot centres 4 units apart
    xs = np.flatnonzero(floor.roads[2 * ((m["top"] + m["aisle_h"] + m["shelf_h"] // 2) // 2)])
    assert xs.size and all(np.ptp(g) >= 4 for g in np.split(xs, np.flatnonzero(np.diff(xs) > 1) + 1))
    default = floor_lib.open_floor()
    assert (floor.walls.sum() > default.walls.sum()) == (aisle < 16)
    # the lanes floor of the same shelves: lanes on the aisles' centre lines, never in a shelf, connected
    import scipy.sparse.csgraph

    lanes = floor_lib.default_floor(aisle)
    assert (lanes.walls == floor.walls).all() and len(lanes.stations) == 62
    assert not (lanes.roads & ~floor.roads).any()
    assert scipy.sparse.csgraph.connected_components(floor_lib.road_graph(lanes.roads)[2])[0] == 1


def test_aisle_width_is_checked_and_belongs_to_the_default_floor():
    env = Warehouse(robot_routes="floor", aisle_width=8)
    assert env.floor.roads.sum() < Warehouse(robot_routes="floor").floor.roads.sum() * 0.5
    for bad in (6, 9, 18, 12.0):
        with pytest.raises(ConfigError, match="aisle_width"):
            Warehouse(aisle_width=bad)
    with pytest.raises(ConfigError, match="aisle_width.*custom layout"):
        Warehouse(layout=CORRIDOR, stations=((6, 4), (42, 4)), aisle_width=12)


def test_invariants_over_random_episodes(warehouse):
    env, params = warehouse
    b, steps = 32, 200
    traj = rollout(env, params, key=jax.random.key(3), num_envs=b, num_steps=steps)
    before, after, done, obs = traj.before, traj.step.state, traj.done, traj.step.observation
    agent_free = env.agent_free_np
    robot_free = geometry.footprint_free(geometry.unit_walls(env.walls), geometry.box_footprint(2))
    for s in (before, after):
        g = s.goal.position
        a = s.agent
        r = s.obstacles.position
        assert agent_free[g[..., 1], g[..., 0]].all(), "goal inside a wall or outside the world"
        assert agent_free[a[..., 1], a[..., 0]].all(), "agent inside a wall"
        assert robot_free[r[..., 1], r[..., 0]].all(), "robot inside a shelf"
        assert env.floor.roads[r[..., 1], r[..., 0]].all()
    # previous obstacles are the obstacles of the step before (except where an episode restarted)
    kept = ~done
    assert (after.previous_obstacles[kept] == before.obstacles.position[kept]).all()
    assert obs.shape == (steps, b, 32, 32, 5) and obs.dtype == np.uint8
    assert done.any()


@pytest.mark.parametrize("refund", [0.0, 0.5, 1.0])
def test_collision_refund_takes_back_the_progress_earned(refund):
    # Walking right at a goal behind an oncoming robot: progress is earned, then the robot is hit.
    env = corridor_env()
    params = env.default_params(goal_move_prob=0.0, progress_weight=4.0, collision_refund=refund)
    state = env.init(jax.random.key(0), params)
    state = place(state, agent=(6, 4), goal=(44, 4), obstacles=robots([(30, 4)], [0], [LEFT]))
    trs = scripted(env, params, state, [RIGHT] * 20)
    last = trs[-1]
    assert bool(last.state.collision)
    progress = float(last.state.episode_progress)
    assert progress > 0.1  # the walk earned something to take back
    returned = float(env.metrics(last.state)["return"])
    assert returned == pytest.approx(-1.0 + (1.0 - refund) * progress, abs=1e-5)
    # the steps before the collision are untouched: only the collision step pays the refund
    np.testing.assert_allclose([float(tr.reward) for tr in trs[:-1]], [4.0 * 2 / env.world_size] * (len(trs) - 1), rtol=1e-5)


def test_collision_refund_is_a_fraction():
    with pytest.raises(ConfigError, match="collision_refund"):
        corridor_env().default_params(collision_refund=1.5)
