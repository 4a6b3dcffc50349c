"""Rollouts for tests: a batch under a policy with automatic reset, and scripted single steps.

``rollout`` is the one batched runner the tests use: ``VecEnv`` (automatic reset) under
``select_action``, scanned and compiled; ``check_env_contract`` replays it environment by
environment. ``scripted`` steps one environment through a list of actions from a given state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.interface import Environment, TimeStep, Transition
from rtmr.core.vector import VecEnv

#: ``select_action(key, timestep) -> [] int32 action`` for one environment (vmapped over a batch)
SelectAction = Callable[[jax.Array, TimeStep], jax.Array]


@struct.dataclass
class Trajectory:
    """A batched rollout: ``first`` has leading [B], every other field [T, B]."""

    first: TimeStep  # the reset
    before: Any  # the state each action was chosen in
    action: jax.Array  # [T, B] int32
    step: TimeStep  # what VecEnv.step returned (with autoreset: state of the new episode where done)
    done: jax.Array  # [T, B] bool, the step ended an episode


def random_action(env: Environment) -> SelectAction:
    """A uniformly random action among ``env.num_actions``."""
    return lambda key, timestep: jax.random.randint(key, (), 0, env.num_actions)


def rollout_fn(
    env: Environment, select_action: SelectAction, num_envs: int, num_steps: int, reset_chunk: int = 8
) -> Callable[[jax.Array, Any], Trajectory]:
    """``run(key, params) -> Trajectory``, pure (jit it). Keys: ``key`` splits into a reset key
    (``VecEnv.reset``) and one key per step, which splits into the actions' key (split over the
    batch) and ``VecEnv.step``'s key."""
    vec = VecEnv(env, num_envs, reset_chunk)
    act = jax.vmap(select_action)

    def run(key: jax.Array, params: Any) -> Trajectory:
        key_reset, key_run = jax.random.split(key)
        first = vec.reset(key_reset, params)

        def body(ts, k):
            k_act, k_step = jax.random.split(k)
            action = jnp.asarray(act(jax.random.split(k_act, num_envs), ts), jnp.int32)
            new = vec.step(k_step, ts.state, action, params)
            return new, (ts.state, action, new, new.done)

        _, (before, action, step, done) = jax.lax.scan(body, first, jax.random.split(key_run, num_steps))
        return Trajectory(first=first, before=before, action=action, step=step, done=done)

    return run


def rollout(
    env: Environment,
    params: Any,
    select_action: SelectAction | None = None,
    key: jax.Array | None = None,
    num_envs: int = 4,
    num_steps: int = 32,
) -> Trajectory:
    """``num_envs`` environments for ``num_steps`` steps (random actions by default), on the host."""
    select_action = random_action(env) if select_action is None else select_action
    key = jax.random.key(0) if key is None else key
    return jax.device_get(jax.jit(rollout_fn(env, select_action, num_envs, num_steps))(key, params))


def scripted(env: Environment, params: Any, state: Any, actions: Sequence[int], key: jax.Array | None = None
             ) -> list[Transition]:
    """Step ``env.transition`` from ``state`` through ``actions``; stop at the first step that
    terminates or truncates. Returns the Transition of every step taken."""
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
