"""What both gridworlds share: the environment contract (bare and wrapped), start states, reward, params."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rtmr.core.interface import LEFT, RIGHT, STAY
from rtmr.core.realtime import RealTimeEnv, make_params
from rtmr.core.validation import ConfigError
from rtmr.envs.evade import Evade
from rtmr.envs.warehouse import Warehouse
from rtmr.testing import check_env_contract, rollout, scripted
from rtmr.testing.gridworld import CORRIDOR, place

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


@pytest.mark.parametrize("wrapped", [False, True], ids=["bare", "realtime"])
def test_environment_contract(env_params, wrapped):
    """Determinism, batch = loop (resets included), one compilation, final metrics, shapes, finiteness."""
    env, params = env_params
    params = params.replace(horizon=jnp.int32(10))  # episodes end (and reset) within the rollout
    other = None
    if isinstance(env, Evade):  # other values of every Evade-specific field as well
        other = env.default_params(horizon=50, goal_move_prob=0.5, obstacle_move_prob=0.1, obstacle_move_min=2,
                                   obstacle_move_max=3, plan_margin=0, progress_weight=0.0, collision_reward=-5.0)
    if wrapped:
        env = RealTimeEnv(env, plan_chunk=1)
        params = make_params(params, 2, 0.01)
        other = None if other is None else make_params(other, 5, 0.5)
    traj = check_env_contract(env, params, other_params=other)
    if wrapped:
        assert traj.step.metrics["plans_delivered"].max() > 0  # the delivery path was exercised


def test_different_keys_give_different_episodes(evade):
    env, params = evade
    a = rollout(env, params, key=jax.random.key(7), num_envs=4, num_steps=5)
    c = rollout(env, params, key=jax.random.key(8), num_envs=4, num_steps=5)
    assert not np.array_equal(a.step.state.agent, c.step.state.agent)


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
