"""Evaluation during and right after training: E fresh episodes, each run to its end.

The trainer's own light evaluator (Brax's ``Evaluator`` in spirit: ``num_eval_envs`` episodes, one
per environment, deterministic actions by default). It stops as soon as every episode has ended,
and reads each episode's metrics on the step it ended (``TimeStep.metrics``). Keys come from the
caller, derived from the run's seed and the evaluation's position, never from the training key,
so evaluating does not change training. The reproduction pipeline's evaluator lives in
``rtmr.eval``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from rtmr.core.vector import VecEnv

#: act(key, states [E], observations [E]) -> executed joint actions [E]
Act = Callable[[jax.Array, Any, Any], jax.Array]


def run_episodes(env: Any, act: Act, key: jax.Array, env_params: Any, num_episodes: int, max_steps: int) -> dict[str, jax.Array]:
    """Per-episode final metrics [E] of ``num_episodes`` episodes (pure; jit it).

    Args:
        env: the real-time environment.
        act: the policy with its method applied.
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


def summarise(per_episode: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """Means over episodes, named ``<metric>`` (rates for 0/1 metrics such as success)."""
    out = {k: jnp.mean(v.astype(jnp.float32)) for k, v in per_episode.items() if k != "done"}
    out["finished"] = jnp.mean(per_episode["done"].astype(jnp.float32))
    return out


def episode_limit(env_params: Any, max_steps: int | None) -> int:
    """``max_steps`` or the environment's horizon (plus one step of slack)."""
    if max_steps is not None:
        return int(max_steps)
    horizon = getattr(env_params.env, "horizon", None)
    if horizon is None:
        return 1000
    return int(horizon) + 1
