"""Helpers for the gridworld tests: small hand-made maps and scripted rollouts."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rtmr.core.interface import STAY
from rtmr.envs.gridworld.motion import Burst
from rtmr.envs.warehouse import Robots

# A 48 × 10-unit corridor: agent and robot centres fit at y in {4, 5, 6}, x in [4, 44].
CORRIDOR = ("#" * 24,) + ("#" + "." * 22 + "#",) * 3 + ("#" * 24,)

# A 40 × 40-unit room with a wall block in the middle (cells 8..11).
ROOM = tuple(
    "".join("#" if (i in (0, 19) or j in (0, 19) or (8 <= i <= 11 and 8 <= j <= 11)) else "." for i in range(20))
    for j in range(20)
)

QUIET = dict(goal_move_prob=0.0, progress_weight=0.0)


def idle_goal(x: int, y: int) -> Burst:
    return Burst(position=jnp.array([x, y], jnp.int32), direction=jnp.int32(0), remaining=jnp.int32(0))


def place(state, agent=None, goal=None, obstacles=None):
    """``state`` with the agent, the goal (idle) or the obstacle state replaced."""
    if agent is not None:
        state = state.replace(agent=jnp.array(agent, jnp.int32))
    if goal is not None:
        state = state.replace(goal=idle_goal(*goal))
    if obstacles is not None:
        state = state.replace(obstacles=obstacles, previous_obstacles=obstacles.position)
    return state


def robots(positions, destinations, directions) -> Robots:
    return Robots(
        position=jnp.array(positions, jnp.int32).reshape(-1, 2),
        destination=jnp.array(destinations, jnp.int32),
        direction=jnp.array(directions, jnp.int32),
    )


def scripted(env, params, state, actions, key=None):
    """Step ``env.transition`` through ``actions``; stop at the first terminated/truncated step.

    Returns:
        list of Transition, one per step taken.
    """
    step = jax.jit(env.transition)
    key = jax.random.key(0) if key is None else key
    out = []
    for a in actions:
        key, sub = jax.random.split(key)
        tr = step(sub, state, jnp.int32(a), params)
        out.append(tr)
        state = tr.state
        if bool(tr.terminated) or bool(tr.truncated):
            break
    return out


def stay(n: int) -> list[int]:
    return [STAY] * n


def random_rollout(env, params, batch: int, steps: int, key):
    """``batch`` environments under random controls for ``steps`` steps (autoreset).

    Returns, on the host, per step [steps, batch, ...]: (state before, state after, done,
    observation after).
    """
    from rtmr.core.vector import VecEnv

    vec = VecEnv(env, batch)

    def run(key):
        key_reset, key_run = jax.random.split(key)
        ts = vec.reset(key_reset, params)

        def body(ts, k):
            k_act, k_step = jax.random.split(k)
            new = vec.step(k_step, ts.state, jax.random.randint(k_act, (batch,), 0, 5), params)
            return new, (ts.state, new.state, new.done, new.observation)

        _, out = jax.lax.scan(body, ts, jax.random.split(key_run, steps))
        return out

    return jax.device_get(jax.jit(run)(key))
