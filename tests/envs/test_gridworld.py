"""What both gridworlds share: start states, reward, determinism, batching, compilation, params."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rtmr.core.interface import LEFT, RIGHT, STAY
from rtmr.core.validation import ConfigError
from rtmr.core.vector import VecEnv
from rtmr.envs.evade import Evade
from rtmr.envs.warehouse import Warehouse
from gridworld_helpers import CORRIDOR, place, scripted

ENVS = ["warehouse", "evade"]


@pytest.fixture(params=ENVS)
def env_params(request, warehouse, evade):
    return {"warehouse": warehouse, "evade": evade}[request.param]


def test_start_states(env_params):
    env, params = env_params
    states = jax.jit(jax.vmap(env.init, in_axes=(0, None)))(jax.random.split(jax.random.key(0), 1024), params)
    a = np.asarray(states.agent)
    g = np.asarray(states.goal.position)
    o = np.asarray(states.obstacles.position)
    assert env.agent_free_np[a[:, 1], a[:, 0]].all() and env.agent_free_np[g[:, 1], g[:, 0]].all()
    assert (a % 2 == 0).all(), "the agent lives on the 2-unit lattice"
    assert (np.linalg.norm(g - a, axis=-1) >= float(params.start_distance)).all()
    clearance = np.linalg.norm(o - a[:, None], axis=-1)
    assert (clearance >= float(params.obstacle_clearance)).all()
    assert (np.asarray(states.previous_obstacles) == o).all()
    assert (np.asarray(states.t) == 0).all()
    # random starts: many different agent positions
    assert len({tuple(p) for p in a}) > 500


def test_progress_term_rewards_only_the_agents_own_approach():
    env = Warehouse(layout=CORRIDOR, stations=((6, 4), (42, 4)), num_obstacles=0)
    params = env.default_params(goal_move_prob=0.0, progress_weight=2.0)
    state = place(env.init(jax.random.key(0), params), agent=(6, 4), goal=(30, 4))
    actions = [STAY, RIGHT, LEFT, STAY] + [RIGHT] * 12
    trs = scripted(env, params, state, actions)
    assert bool(trs[-1].state.success)
    rewards = np.array([float(tr.reward) for tr in trs])
    step = 2.0 * 2 / env.world_size  # one 2-unit move straight at the goal
    # Stay earns nothing (no bonus for surviving); towards and away are +/- one step's worth
    assert rewards[0] == 0.0 and rewards[3] == 0.0
    assert rewards[1] == pytest.approx(step) and rewards[2] == pytest.approx(-step)
    # the progress adds up to the distance closed (24 units at the start, 2 at contact) + success
    final_gap = abs(30 - int(trs[-1].state.agent[0]))
    assert final_gap == 2
    assert rewards.sum() == pytest.approx(2.0 * (24 - final_gap) / env.world_size + 1.0, rel=1e-5)
    # the terminal step is rewarded for its move only: ending an episode is worth nothing extra
    assert rewards[-1] == pytest.approx(step + 1.0, rel=1e-5)


def _rollout(env, params, key, b, steps):
    vec = VecEnv(env, b)
    key_reset, key_run = jax.random.split(key)
    ts = vec.reset(key_reset, params)

    def body(ts, k):
        k_act, k_step = jax.random.split(k)
        action = jax.random.randint(k_act, (b,), 0, 5)
        ts = vec.step(k_step, ts.state, action, params)
        return ts, (action, ts.state, ts.reward, ts.observation)

    return jax.lax.scan(body, ts, jax.random.split(key_run, steps))[1]


def test_same_key_same_episode(evade):
    env, params = evade
    run = jax.jit(lambda k: _rollout(env, params, k, 4, 40))
    a = jax.device_get(run(jax.random.key(7)))
    b = jax.device_get(run(jax.random.key(7)))
    c = jax.device_get(run(jax.random.key(8)))
    chex.assert_trees_all_equal(a, b)
    assert not np.array_equal(a[1].agent, c[1].agent)


def test_vmap_equals_a_python_loop(warehouse):
    env, params = warehouse
    b, steps = 3, 10
    vec = VecEnv(env, b)
    key = jax.random.key(11)
    ts = jax.jit(vec.reset)(key, params)
    singles = [jax.tree.map(lambda x, i=i: x[i], jax.device_get(ts.state)) for i in range(b)]
    step_vec = jax.jit(vec.step)

    @jax.jit
    def step_one(key_step, key_reset, state, action):
        """One environment by itself: transition, reset when done, observe."""
        tr = env.transition(key_step, state, action, params)
        done = tr.terminated | tr.truncated
        new = jax.tree.map(lambda r, s: jnp.where(done, r, s), env.init(key_reset, params), tr.state)
        return new, env.observe(new, params), tr.reward

    for t in range(steps):
        key, k_step = jax.random.split(jax.random.fold_in(key, t))
        actions = jnp.array([t % 5, (t + 2) % 5, STAY], jnp.int32)
        ts = step_vec(k_step, ts.state, actions, params)
        host = jax.device_get(ts)
        keys = jax.random.split(k_step, (2, b))
        for i in range(b):
            singles[i], obs, reward = jax.device_get(step_one(keys[0, i], keys[1, i], singles[i], actions[i]))
            chex.assert_trees_all_equal(jax.tree.map(lambda x, i=i: x[i], host.state), singles[i])
            np.testing.assert_array_equal(host.observation[i], obs)
            assert float(host.reward[i]) == pytest.approx(float(reward))


def test_step_compiles_once_for_new_param_values(evade):
    env, params = evade

    @jax.jit
    @chex.assert_max_traces(n=1)
    def step(key, state, action, params):
        return env.step(key, state, action, params)

    state = env.init(jax.random.key(0), params)
    step(jax.random.key(1), state, jnp.int32(0), params)
    other = env.default_params(horizon=50, goal_move_prob=0.5, obstacle_move_prob=0.1, obstacle_move_min=2,
                               obstacle_move_max=3, plan_margin=0, progress_weight=0.0, collision_reward=-5.0)
    ts = step(jax.random.key(2), state, jnp.int32(3), other)
    step(jax.random.key(3), ts.state, jnp.int32(1), params)


@pytest.mark.parametrize(
    "field, value",
    [
        ("horizon", 0),
        ("horizon", 2.5),
        ("goal_move_prob", 1.5),
        ("goal_move_min", 0),
        ("goal_move_max", 3),  # < goal_move_min (5 by default in Evade)
        ("collision_reward", 1.0),
        ("progress_weight", -1.0),
        ("start_distance", -1.0),
        ("obstacle_clearance", -2.0),
        ("plan_margin", -1),
        ("obstacle_move_prob", -0.1),
        ("obstacle_move_max", 4),  # < obstacle_move_min
    ],
)
def test_out_of_range_params_are_refused(evade, field, value):
    env, _ = evade
    with pytest.raises(ConfigError, match=field):
        env.default_params(**{field: value})


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(num_obstacles=-1), "num_obstacles"),
        (dict(view_size=31), "view_size"),
        (dict(plan_capacity=1), "plan_capacity"),
        (dict(plan_resolution=3), "plan_resolution"),
        (dict(start_candidates=0), "start_candidates"),
        (dict(layout=("###", "#.")), "layout"),
    ],
)
def test_bad_static_settings_are_refused(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        Evade(**kwargs)


def test_bad_warehouse_stations_are_refused():
    with pytest.raises(ConfigError, match="stations"):
        Warehouse(layout=CORRIDOR, stations=((6, 4), (1, 1)))
    with pytest.raises(ConfigError, match="stations"):
        Warehouse(layout=CORRIDOR, stations=((6, 4),))
