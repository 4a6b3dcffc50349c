"""Evaluation during and right after training: E fresh episodes, each run to its end.

The trainer's own light evaluator (episodes run by ``rtmr.core.vector.run_first_episodes``;
Brax's ``Evaluator`` in spirit: ``num_eval_envs`` episodes, one
per environment, deterministic actions by default). It stops as soon as every episode has ended,
and reads each episode's metrics on the step it ended (``TimeStep.metrics``). Keys come from the
caller, derived from the run's seed and the evaluation's position, never from the training key,
so evaluating does not change training. The reproduction pipeline's evaluator lives in
``rtmr.eval``.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp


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
