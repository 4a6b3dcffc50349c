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

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from rtmr.core.batching import map_where
from rtmr.core.interface import Environment, TimeStep
from rtmr.core.validation import check_int


class VecEnv:
    """B copies of ``env`` sharing ``params``; every array in its states has a leading [B]."""

    def __init__(self, env: Environment, num_envs: int, reset_chunk: int = 8):
        check_int("num_envs", num_envs, 1)
        check_int("reset_chunk", reset_chunk, 1)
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
        tr = self.env.batch_transition(keys[0], state, action, params)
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


def run_first_episodes(env: Any, act: Callable[[jax.Array, Any, Any], jax.Array], key: jax.Array, env_params: Any, num_episodes: int, max_steps: int) -> dict[str, jax.Array]:
    """Final metrics [E] of the first episode of each of ``num_episodes`` environments (pure; jit
    it). Stops as soon as every first episode has ended. The trainer's evaluator and
    ``rtmr.agents.measure`` run episodes with it.

    Args:
        env: the real-time environment.
        act: ``act(key, states [E], observations [E]) -> joint actions [E]`` (any method applied).
        key: randomness for the episodes and the policy.
        env_params: params (δ as evaluated).
        num_episodes: E (static).
        max_steps: most steps per episode (static).

    Returns:
        name -> [E] float32 metrics, plus ``done`` [E] bool (False for an episode cut at max_steps).
    """
    vec = VecEnv(env, num_episodes)
    key_reset, key_run = jax.random.split(key)
    ts = vec.reset(key_reset, env_params)
    final = jax.tree.map(jnp.zeros_like, ts.metrics)
    finished = jnp.zeros((num_episodes,), bool)

    def cond(carry):
        _, finished, _, t, _ = carry
        return (t < max_steps) & ~jnp.all(finished)

    def body(carry):
        ts, finished, final, t, key = carry
        key, key_act, key_env = jax.random.split(key, 3)
        action = act(key_act, ts.state, ts.observation)
        nxt = vec.step(key_env, ts.state, action, env_params)
        ended = nxt.done & ~finished
        final = jax.tree.map(lambda m, f: jnp.where(ended, m, f), nxt.metrics, final)
        return nxt, finished | ended, final, t + 1, key

    _, finished, final, _, _ = jax.lax.while_loop(cond, body, (ts, finished, final, jnp.int32(0), key_run))
    return {**final, "done": finished}
