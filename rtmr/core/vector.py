"""A batch of environments stepped together, with automatic reset.

``VecEnv`` is what trainers and evaluators drive. A step runs, for a batch of B environments:

1. the batched transition (for the real-time wrapper: plans computed only where delivered);
2. a reset of the environments whose episode ended, computed only for those (``map_where``), so
   a costly start-state generator is not on the hot path of every step;
3. the observation of every (possibly new) state.

Keys: ``step(key, ...)`` splits ``key`` into ``[2, B]`` keys, row 0 for the transitions and
row 1 for the resets, so a Python loop over single environments can reproduce a batch exactly.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from rtmr.core.batching import map_where
from rtmr.core.interface import Environment, TimeStep, require


class VecEnv:
    """B copies of ``env`` sharing ``params``; every array in its states has a leading [B]."""

    def __init__(self, env: Environment, num_envs: int, reset_chunk: int = 8):
        require(isinstance(num_envs, int) and num_envs >= 1, "num_envs", num_envs, "an integer >= 1")
        require(isinstance(reset_chunk, int) and reset_chunk >= 1, "reset_chunk", reset_chunk, "an integer >= 1")
        self.env = env
        self.num_envs = num_envs
        self.reset_chunk = reset_chunk

    @property
    def num_actions(self) -> int:
        return self.env.num_actions

    def reset(self, key: jax.Array, params: Any) -> TimeStep:
        keys = jax.random.split(key, self.num_envs)
        return jax.vmap(self.env.reset, in_axes=(0, None))(keys, params)

    def step(self, key: jax.Array, state: Any, action: jax.Array, params: Any) -> TimeStep:
        """Step every environment; finished ones restart. Returns a TimeStep with leading [B]."""
        keys = jax.random.split(key, (2, self.num_envs))
        batch_transition = getattr(self.env, "batch_transition", None)
        if batch_transition is None:
            tr = jax.vmap(self.env.transition, in_axes=(0, 0, 0, None))(keys[0], state, action, params)
        else:
            tr = batch_transition(keys[0], state, action, params)
        metrics = jax.vmap(self.env.metrics)(tr.state)
        done = jnp.logical_or(tr.terminated, tr.truncated)
        state = map_where(lambda k: self.env.init(k, params), done, keys[1], tr.state, self.reset_chunk)
        observation = jax.vmap(self.env.observe, in_axes=(0, None))(state, params)
        return TimeStep(
            state=state,
            observation=observation,
            reward=tr.reward,
            terminated=tr.terminated,
            truncated=tr.truncated,
            metrics=metrics,
        )
