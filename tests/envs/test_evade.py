"""Evade: blob bursts, blob collisions and invariants over random play."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.interface import MOVES, RIGHT
from rtmr.envs.evade import Evade
from rtmr.envs.gridworld.motion import Burst
from rtmr.testing import rollout, scripted
from rtmr.testing.gridworld import QUIET, ROOM, place


def bursts(positions: np.ndarray, remaining: np.ndarray, direction: np.ndarray):
    """Check burst motion step by step; returns the durations of the bursts that started.

    positions [T + 1, K, 2], remaining [T + 1, K], direction [T + 1, K] (index 0 is the start).
    """
    durations = []
    moves = np.asarray(MOVES)
    for t in range(1, len(positions)):
        step = positions[t] - positions[t - 1]
        was_idle = remaining[t - 1] == 0
        started = was_idle & (remaining[t] > 0)
        durations += (remaining[t][started] + 1).tolist()
        moving = ~was_idle | started
        # an idle mover that does not start stays put
        assert (step[~moving] == 0).all()
        # a moving one moves 1 unit in its heading, or is blocked and stays (then turns)
        heading = np.where(started, direction[t], direction[t - 1])
        expected = moves[heading]
        moved = (step == expected).all(-1)
        blocked = (step == 0).all(-1)
        assert (moved | blocked)[moving].all()
        assert (remaining[t][moving] == np.where(started, remaining[t], remaining[t - 1] - 1)[moving]).all()
    return durations


def test_blobs_move_only_in_bursts_of_5_to_20_steps():
    env = Evade(layout=ROOM, num_obstacles=8)
    params = env.default_params()
    obstacles = env.init(jax.random.key(0), params).obstacles

    def body(obs, key):
        new = env.move_obstacles(key, obs, params)
        return new, new

    _, trace = jax.jit(lambda o: jax.lax.scan(body, o, jax.random.split(jax.random.key(1), 3000)))(obstacles)
    pos = np.concatenate([np.asarray(obstacles.position)[None], np.asarray(trace.position)])
    rem = np.concatenate([np.asarray(obstacles.remaining)[None], np.asarray(trace.remaining)])
    dirs = np.concatenate([np.asarray(obstacles.direction)[None], np.asarray(trace.direction)])
    durations = np.array(bursts(pos, rem, dirs))
    assert durations.min() == 5 and durations.max() == 20
    assert len(np.unique(durations)) == 16
    # an idle blob starts with probability 0.25 per step
    idle_steps = (rem[:-1] == 0).sum()
    rate = len(durations) / idle_steps
    assert 0.2 < rate < 0.3
    assert env.blob_free[pos[..., 1], pos[..., 0]].all(), "a blob entered a wall"


def test_goal_starts_moving_only_when_idle_and_keeps_out_of_walls():
    env = Evade(layout=ROOM, num_obstacles=1)
    params = env.default_params(goal_move_prob=0.25)
    state = env.init(jax.random.key(0), params)
    goal = state.goal

    def body(g, key):
        from rtmr.envs.gridworld.motion import burst_step

        new = burst_step(key, g, env.agent_free, params.goal_move_prob, params.goal_move_min, params.goal_move_max)
        return new, new

    _, trace = jax.jit(lambda g: jax.lax.scan(body, g, jax.random.split(jax.random.key(2), 4000)))(goal)
    pos = np.concatenate([np.asarray(goal.position)[None, None], np.asarray(trace.position)[:, None]])
    rem = np.concatenate([np.asarray(goal.remaining)[None, None], np.asarray(trace.remaining)[:, None]])
    dirs = np.concatenate([np.asarray(goal.direction)[None, None], np.asarray(trace.direction)[:, None]])
    durations = np.array(bursts(pos, rem, dirs))
    assert durations.min() == 5 and durations.max() == 10  # Evade's goal: 5-10 steps
    assert env.agent_free_np[pos[..., 1], pos[..., 0]].all(), "the goal entered a wall"
    assert len({tuple(p) for p in pos[:, 0]}) > 50  # it does get around the room


def test_blob_touching_the_agent_is_a_collision():
    env = Evade(layout=ROOM, num_obstacles=1)
    params = env.default_params(**QUIET)
    blob = Burst(position=jnp.array([[30, 6]], jnp.int32), direction=jnp.array([0], jnp.int32),
                 remaining=jnp.array([0], jnp.int32))
    state = place(env.init(jax.random.key(0), params), agent=(6, 6), goal=(6, 34), obstacles=blob)
    params = params.replace(obstacle_move_prob=jnp.float32(0.0))  # the blob stands still
    trs = scripted(env, params, state, [RIGHT] * 20)
    # contact: the agent's right edge x + 2 closer than 6 to the blob centre 30, so x > 22; at
    # x = 22 the two only touch (distance exactly 6), which is not a collision
    assert len(trs) == 9
    assert int(trs[-2].state.agent[0]) == 22 and not bool(trs[-2].terminated)
    assert int(trs[-1].state.agent[0]) == 24
    m = env.metrics(trs[-1].state)
    assert float(m["collision"]) == 1.0 and float(m["success"]) == 0.0


def test_invariants_over_random_episodes(evade):
    env, params = evade
    b, steps = 32, 200
    traj = rollout(env, params, key=jax.random.key(4), num_envs=b, num_steps=steps)
    before, after, done = traj.before, traj.step.state, traj.done
    blob_free = np.asarray(env.blob_free)
    for s in (before, after):
        g, o = s.goal.position, s.obstacles.position
        assert env.agent_free_np[g[..., 1], g[..., 0]].all(), "goal inside a wall or outside the world"
        assert blob_free[o[..., 1], o[..., 0]].all(), "blob inside a wall or outside the world"
        assert ((o >= 6) & (o <= 154)).all()
    kept = ~done
    assert (after.previous_obstacles[kept] == before.obstacles.position[kept]).all()
    step = np.abs(after.obstacles.position - before.obstacles.position).sum(-1)[kept]
    assert set(np.unique(step).tolist()) <= {0, 1}, "blobs move 1 unit per step"
