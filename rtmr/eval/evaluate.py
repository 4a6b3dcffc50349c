"""Evaluation protocol (paper, Section 6.4): fresh episodes, one per slot, run to their end.

Every episode ``i`` has its own keys, derived from a fixed evaluation root that no training run
uses (``EVAL_SEED``): the start state from ``fold_in(reset_root, i)`` and the step-``t``
randomness from ``fold_in(fold_in(step_root, i), t)``. Any method and any seed evaluated with the
same ``episodes`` count therefore meets the same start states and, as long as its actions do not
change how the environment uses its keys, the same obstacle and goal motion.

Metrics per episode are read from the step on which it ended (``TimeStep.metrics``):
success, collision, time-out (truncated without termination), length, plans requested (the
paper's "planner calls"), plans delivered and requests that discarded a computation in progress.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.validation import ConfigError
from rtmr.core.realtime import RealTimeEnv, RealTimeParams
from rtmr.core.vector import episode_keys, in_chunks, run_episodes, summary_name

#: Root of every evaluation key; independent of the training seeds (which start from 0).
EVAL_SEED = 2_048_000_020

#: act(keys [E], states [E], observations [E]) -> joint actions [E] int32
BatchPolicy = Callable[[jax.Array, Any, Any], jax.Array]


def horizon(params: RealTimeParams) -> int:
    """The episode time limit the protocol runs to (the environment's ``horizon``)."""
    value = getattr(params.env, "horizon", None)
    if value is None:
        raise ConfigError("evaluation needs the environment params to have a 'horizon' field")
    return int(value)


def make_rollout(env: RealTimeEnv, act: BatchPolicy, num_steps: int, trace: Callable | None = None) -> Callable:
    """A jitted function (params, episode_ids [E]) -> per-episode results [E] (dict of arrays), the
    episodes run by ``rtmr.core.vector.run_episodes`` with keys from the evaluation root
    (``episode_keys``). ``trace``: see ``run_episodes`` (adds ``"steps"``, [T, E] per field)."""

    def rollout(params: RealTimeParams, episode_ids: jax.Array) -> dict[str, jax.Array]:
        keys = episode_keys(jax.random.key(EVAL_SEED), episode_ids)
        return run_episodes(env, act, params, keys, num_steps, trace)

    return jax.jit(rollout)


def evaluate(
    env: RealTimeEnv,
    params: RealTimeParams,
    act: BatchPolicy,
    episodes: int = 2048,
    batch: int = 512,
    progress: Callable[[int, int], None] | None = None,
    discount: float | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` evaluation episodes and summarise them.

    Args:
        env, params: the real-time environment and its params (δ as evaluated).
        act: the batched policy, with any method override already applied.
        episodes: how many episodes (the paper: 2048).
        batch: episodes run together (static; the last chunk is padded).
        progress: called with (episodes done, episodes) after each chunk.
        discount: γ in (0, 1]; when given, each episode's discounted return Σ_t γ^t r_t (r the
            real-time reward R_e − r^p · a^p, t from 0) is added as ``discounted_return`` (and its
            mean to the summary): the objective a learner with that γ maximises, up to the
            horizon. Every episode then runs all ``horizon`` steps (the per-step trace).

    Returns:
        {"summary": {...rates and means...}, "episodes": {name: list per episode}}
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} is not allowed: it must be >= 1")
    if discount is not None and not 0.0 < discount <= 1.0:
        raise ConfigError(f"discount={discount} is not allowed: it must be in (0, 1]")
    batch = min(batch, episodes)
    trace = None if discount is None else (
        lambda keys, states, observations, actions, tr: {"reward": tr.reward, "t": states.t})
    rollout = make_rollout(env, act, horizon(params), trace)

    def chunk(start: int, keep: int) -> dict[str, np.ndarray]:
        out = jax.device_get(rollout(params, jnp.arange(start, start + batch, dtype=jnp.int32)))
        if discount is not None:
            steps = out.pop("steps")
            out["discounted_return"] = discounted_returns(steps, steps["reward"], discount)
        return {k: np.asarray(v)[:keep] for k, v in out.items()}

    per_episode = in_chunks(episodes, batch, chunk, progress=progress)
    if not per_episode["done"].all():
        raise RuntimeError("an evaluation episode did not end within the horizon; is 'horizon' the time limit?")
    return {"summary": summarise(per_episode), "episodes": {k: v.tolist() for k, v in per_episode.items()}}


def discounted_returns(steps: dict[str, np.ndarray], rewards: np.ndarray, discount: float) -> np.ndarray:
    """[E] Σ_t γ^t r_t of each episode over the steps it took: ``steps`` a rollout's per-step
    trace (``active`` and ``t``, [T, E]), ``rewards`` [T, E] paid on those steps."""
    weights = np.where(steps["active"], np.float64(discount) ** steps["t"], 0.0)
    return np.sum(weights * rewards, axis=0)


def summarise(per_episode: dict[str, np.ndarray]) -> dict[str, float]:
    """Rates and means over episodes, under ``rtmr.core.vector.summary_name``'s names (those of the
    training records too). success + collision + timeout = 1 for the gridworlds."""
    out: dict[str, float] = {"episodes": int(len(per_episode["done"]))}
    for name in ("success", "collision", "timeout", "length", "plans_requested", "plans_delivered",
                 "plans_discarded", "return"):  # the tables' metrics, zero for an environment without one
        out[summary_name(name)] = float(np.asarray(per_episode.get(name, np.zeros(out["episodes"])), np.float64).mean())
    if "discounted_return" in per_episode:  # only when measured (``evaluate(discount=...)``)
        out[summary_name("discounted_return")] = float(np.mean(np.asarray(per_episode["discounted_return"], np.float64)))
    return out
