"""Planners apart from the environment: the registered ones, host planners through one callback
per batched step, the host BFS equal to the JAX BFS (ties included), errors that reach the user."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import rtmr
from rtmr.core.planner import HostPlanner, grid_shortest_path, grid_shortest_path_host
from rtmr.core.validation import ConfigError
from rtmr.core.vector import VecEnv


_SEARCH = jax.jit(grid_shortest_path, static_argnums=3)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([(13, 17), (6, 30)]), st.sampled_from([2, 5, 64]))
def test_the_host_search_finds_the_jax_searchs_path(seed, shape, capacity):
    rng = np.random.default_rng(seed)  # one shape and capacity per compile: a few compiles in all
    h, w = shape
    free = rng.random((h, w)) > rng.uniform(0.0, 0.6)
    start = np.array([rng.integers(0, w), rng.integers(0, h)])
    goal = np.array([rng.integers(0, w), rng.integers(0, h)])
    want = _SEARCH(jnp.asarray(free), jnp.asarray(start), jnp.asarray(goal), capacity)
    cells, count, reached = grid_shortest_path_host(free, start, goal, capacity)
    assert (count, reached) == (int(want.count), bool(want.reached))
    np.testing.assert_array_equal(cells[:count], np.asarray(want.cells)[:count])


def _run(planner, steps=40, num_envs=8):
    env, params = rtmr.make("Warehouse-v2", delay=3, view_size=8, planner=planner)
    vec = VecEnv(env, num_envs)
    ts = vec.reset(jax.random.key(0), params)
    step = jax.jit(lambda k, s, a: vec.step(k, s, a, params))
    rng = np.random.default_rng(0)
    plans = []
    for t in range(steps):
        action = jnp.asarray(rng.integers(0, 5, num_envs) + 5 * (rng.random(num_envs) < 0.2), jnp.int32)
        ts = step(jax.random.key(t), ts.state, action)
        plans.append(jax.device_get(ts.state.plan))
    return plans


def test_bfs_and_bfs_host_deliver_the_same_plans_in_batched_steps():
    own, bfs, host = _run(None), _run("bfs"), _run("bfs-host")
    assert sum(int((p.count > 0).sum()) for p in own) > 20  # plans were delivered
    for a, b, c in zip(own, bfs, host):
        for x, y, z in zip(jax.tree.leaves(a), jax.tree.leaves(b), jax.tree.leaves(c)):
            np.testing.assert_array_equal(x, y)
            np.testing.assert_array_equal(x, z)


def test_a_host_planner_sends_only_the_delivering_environments_in_chunks():
    from rtmr.envs.gridworld.planners import GridBFSHost

    sent, searched = [], []

    class Counting(GridBFSHost):
        def __init__(self):
            super().__init__()
            self.chunk = 2  # fewer than a step's deliveries now and then: several callbacks a step
            inner = self.search
            self.search = lambda problem, capacity: (searched.append(1), inner(problem, capacity))[1]

        def _run(self, problems, deliver, capacity):
            sent.append(np.shape(deliver))
            return super()._run(problems, deliver, capacity)

    own, host = _run(None), _run(Counting())
    for a, b in zip(own, host):
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
            np.testing.assert_array_equal(x, y)
    assert set(sent) == {(2,)}  # every callback carries one chunk, never the batch of 8
    assert len(searched) > len(sent) / 2 > 1  # most chunks are full; only deliveries are searched


def test_a_host_planner_serves_a_single_step_and_its_errors_reach_the_caller():
    env, params = rtmr.make("Warehouse-v2", delay=1, view_size=8, planner="bfs-host")
    ts = env.reset(jax.random.key(0), params)
    ts = env.step(jax.random.key(1), ts.state, jnp.int32(4 + 5), params)  # stay and ask
    ts = env.step(jax.random.key(2), ts.state, jnp.int32(4), params)  # delivered
    own, own_params = rtmr.make("Warehouse-v2", delay=1, view_size=8)
    want = own.env.plan(ts.state.request_state, own_params.env)
    assert int(ts.state.plan.count) == int(want.count) > 1

    def broken(problem, capacity):
        raise ValueError("the planner's own message")

    bad = HostPlanner(broken, name="broken")
    env, params = rtmr.make("Warehouse-v2", delay=1, view_size=8, planner=bad)
    ts = env.reset(jax.random.key(0), params)
    ts = env.step(jax.random.key(1), ts.state, jnp.int32(9), params)
    with pytest.raises(Exception, match="the planner's own message"):
        jax.block_until_ready(env.step(jax.random.key(2), ts.state, jnp.int32(4), params))


def test_planners_are_named_registered_or_imported_and_refused_where_they_cannot_serve():
    assert {"bfs", "bfs-host"} <= set(rtmr.registry.planner_names())
    with pytest.raises(ConfigError, match="registered planners are bfs, bfs-host"):
        rtmr.make("Warehouse-v2", planner="astar")
    with pytest.raises(ConfigError, match="planner='bfs' is not allowed on ToyMaze: it plans on a gridworld's lattice"):
        rtmr.make("ToyMaze-v0", planner="bfs")
    env, _ = rtmr.make("Warehouse-v2", view_size=8, planner="rtmr.envs.gridworld.planners:GridBFSHost")
    assert env.planner.name == "bfs-host"
    with pytest.raises(ConfigError, match="is not a Planner"):
        rtmr.make("Warehouse-v2", planner="rtmr.core.planner:Plan")


def test_the_command_line_records_the_planner_as_an_environment_option():
    from rtmr.train.commands import parse

    config, _ = parse(["--preset", "smoke", "--planner", "bfs-host"]).resolved()
    assert config.env.options == {"planner": "bfs-host"}
    with pytest.raises(ConfigError, match="give it once"):
        parse(["--preset", "smoke", "--planner", "bfs-host", "--options", "planner=bfs"]).resolved()


@pytest.mark.slow
def test_the_same_seed_gives_the_same_training_with_bfs_and_bfs_host(tmp_path):
    from rtmr.train.config import EnvConfig, RunOptions
    from rtmr.train.loop import train_run
    from rtmr.train.presets import preset

    results = []
    for planner in ("bfs", "bfs-host"):
        config = dataclasses.replace(preset("smoke"), env=EnvConfig(options={"view_size": 8, "planner": planner}))
        run = RunOptions(out=tmp_path / planner, progress=False, tensorboard=False, checkpoint_every_s=0)
        results.append(train_run(config, run))
    assert results[0]["seeds"] == results[1]["seeds"]
    assert results[0]["mean"]["plans_per_episode"] > 0


def test_the_astar_example_finds_shortest_paths_and_serves_warehouse(monkeypatch):
    import pathlib

    monkeypatch.syspath_prepend(str(pathlib.Path(__file__).resolve().parents[2]))
    from examples.astar import AStar, weighted_astar

    rng = np.random.default_rng(1)
    for _ in range(40):
        free = rng.random((12, 15)) > 0.3
        start, goal = np.array([rng.integers(0, 15), rng.integers(0, 12)]), np.array([rng.integers(0, 15), rng.integers(0, 12)])
        free[start[1], start[0]] = free[goal[1], goal[0]] = True
        path, expanded = weighted_astar(free, start, goal)
        cells, _, reached = grid_shortest_path_host(free, start, goal, 400)
        if reached:
            want = np.asarray(_SEARCH(jnp.asarray(free), jnp.asarray(start), jnp.asarray(goal), 400).length)
            assert len(path) - 1 == int(want) and expanded >= 1
            assert all(free[y, x] for x, y in path) and tuple(path[-1]) == tuple(goal)
    env, params = rtmr.make("Warehouse-v2", delay=2, view_size=8, planner="examples.astar:planner")
    assert isinstance(env.planner, AStar) and env.planner.name == "astar-w1"
    plans = _run(env.planner, steps=12)
    assert max(int(p.count.max()) for p in plans) > 1
