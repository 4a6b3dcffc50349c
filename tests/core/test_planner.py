"""The grid planner against a plain BFS reference (networkx) on random grids."""

import jax
import jax.numpy as jnp
import networkx as nx
import numpy as np
import pytest

from rtmr.core.validation import ConfigError
from rtmr.core.planner import bfs_distances, empty_plan, grid_shortest_path


def reference_graph(free):
    h, w = free.shape
    g = nx.grid_2d_graph(w, h)  # nodes (x, y)
    g.remove_nodes_from([(x, y) for x in range(w) for y in range(h) if not free[y, x]])
    return g


def check_path(cells, free, start, target):
    cells = [tuple(c) for c in cells]
    assert cells[0] == tuple(start) and cells[-1] == tuple(target)
    for (x0, y0), (x1, y1) in zip(cells, cells[1:]):
        assert abs(x0 - x1) + abs(y0 - y1) == 1, "consecutive cells must be 4-adjacent"
    for x, y in cells[1:]:
        assert free[y, x], "the path must not pass through an occupied cell"


@pytest.fixture(scope="module")
def batched_planner():
    return jax.jit(jax.vmap(lambda f, s, g: grid_shortest_path(f, s, g, capacity=256)))


@pytest.mark.parametrize("density", [0.1, 0.25, 0.35])
def test_matches_bfs_reference_on_random_grids(batched_planner, density):
    rng = np.random.default_rng(int(density * 100))
    n, h, w = 120, 12, 15
    free = rng.random((n, h, w)) > density
    starts = np.stack([rng.integers(0, w, n), rng.integers(0, h, n)], axis=1)
    goals = np.stack([rng.integers(0, w, n), rng.integers(0, h, n)], axis=1)
    free[np.arange(n), starts[:, 1], starts[:, 0]] = True
    free[np.arange(n), goals[:, 1], goals[:, 0]] = True
    out = batched_planner(jnp.asarray(free), jnp.asarray(starts, jnp.int32), jnp.asarray(goals, jnp.int32))
    reached_count = 0
    for i in range(n):
        g = reference_graph(free[i])
        s, t = tuple(starts[i]), tuple(goals[i])
        reachable = nx.single_source_shortest_path_length(g, s)
        cells = np.asarray(out.cells[i][: int(out.count[i])])
        if t in reachable:
            reached_count += 1
            assert bool(out.reached[i])
            assert int(out.length[i]) == reachable[t]
            check_path(cells, free[i], s, t)
        else:
            assert not bool(out.reached[i])
            # the nearest reachable cell to the goal, ties broken by path length
            best = min(reachable, key=lambda c: ((c[0] - t[0]) ** 2 + (c[1] - t[1]) ** 2, reachable[c]))
            end = tuple(cells[-1])
            d2 = lambda c: (c[0] - t[0]) ** 2 + (c[1] - t[1]) ** 2  # noqa: E731
            assert d2(end) == d2(best) and reachable[end] == reachable[best]
            assert int(out.length[i]) == reachable[end]
            check_path(cells, free[i], s, end)
    assert reached_count > n // 3  # the fixture exercises both branches
    assert reached_count < n or density < 0.3


def test_bfs_distances_match_the_reference_and_stop_at_the_goal_layer():
    rng = np.random.default_rng(7)
    h, w = 10, 13
    unreached = h * w
    for _ in range(20):
        free = rng.random((h, w)) > 0.25
        start = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        goal = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        free[start[1], start[0]] = free[goal[1], goal[0]] = True
        reachable = nx.single_source_shortest_path_length(reference_graph(free), start)
        expected = np.full((h, w), unreached)
        for (x, y), d in reachable.items():
            expected[y, x] = d
        whole = np.asarray(bfs_distances(jnp.asarray(free), jnp.asarray(start, jnp.int32)))
        np.testing.assert_array_equal(whole, expected)
        stopped = np.asarray(bfs_distances(jnp.asarray(free), jnp.asarray(start, jnp.int32), jnp.asarray(goal, jnp.int32)))
        last = reachable.get(goal, max(reachable.values()))  # the goal's layer, or all of them
        np.testing.assert_array_equal(stopped, np.where(expected <= last, expected, unreached))


def test_occupied_start_counts_as_free():
    free = np.ones((5, 5), bool)
    free[2, 2] = False
    path = grid_shortest_path(jnp.asarray(free), jnp.array([2, 2]), jnp.array([4, 2]), 16)
    assert bool(path.reached) and int(path.length) == 2


def test_walled_in_goal_gives_a_partial_path_to_the_nearest_reachable_cell():
    free = np.ones((7, 7), bool)
    free[2:5, 2:5] = False  # a block around the goal at (3, 3)
    free[3, 3] = True
    path = grid_shortest_path(jnp.asarray(free), jnp.array([0, 3]), jnp.array([3, 3]), 16)
    assert not bool(path.reached)
    np.testing.assert_array_equal(np.asarray(path.cells[int(path.count) - 1]), [1, 3])


def test_long_paths_are_downsampled_keeping_both_ends():
    h, w = 3, 60
    free = np.ones((h, w), bool)
    for capacity in (2, 3, 7, 10, 59, 60, 61):
        path = grid_shortest_path(jnp.asarray(free), jnp.array([0, 1]), jnp.array([w - 1, 1]), capacity)
        count = int(path.count)
        assert 2 <= count <= capacity
        cells = np.asarray(path.cells[:count])
        np.testing.assert_array_equal(cells[0], [0, 1])
        np.testing.assert_array_equal(cells[-1], [w - 1, 1])
        assert np.all(np.diff(cells[:, 0]) > 0)  # in order along the path
        if capacity >= w:
            assert count == w  # no downsampling needed: every cell


def test_start_equals_goal():
    free = jnp.ones((4, 4), bool)
    path = grid_shortest_path(free, jnp.array([1, 1]), jnp.array([1, 1]), 8)
    assert int(path.count) == 1 and int(path.length) == 0 and bool(path.reached)


def test_capacity_must_hold_start_and_end():
    for bad in (0, 1, -5):
        with pytest.raises(ConfigError, match="plan_capacity"):
            empty_plan(bad)
        with pytest.raises(ConfigError, match="plan_capacity"):
            grid_shortest_path(jnp.ones((3, 3), bool), jnp.array([0, 0]), jnp.array([2, 2]), bad)
