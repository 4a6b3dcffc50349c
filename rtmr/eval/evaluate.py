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

from rtmr.core.realtime import RealTimeEnv, RealTimeParams

#: Root of every evaluation key; independent of the training seeds (which start from 0).
EVAL_SEED = 2_048_000_020

#: act(keys [E], states [E], observations [E]) -> joint actions [E] int32
BatchPolicy = Callable[[jax.Array, Any, Any], jax.Array]


def _horizon(params: RealTimeParams) -> int:
    horizon = getattr(params.env, "horizon", None)
    if horizon is None:
        raise ValueError("evaluation needs the environment params to have a 'horizon' field")
    return int(horizon)


def make_rollout(env: RealTimeEnv, act: BatchPolicy, num_steps: int, trace: Callable | None = None) -> Callable:
    """A jitted function (params, episode_ids [E]) -> per-episode results [E] (dict of arrays).

    With ``trace(act_keys [E], states [E], observations [E], actions [E], transition) -> {name: [E]}``
    the results also hold ``"steps"``: those fields for every step, [T, E], plus ``active`` [T, E]
    bool (the episode had not ended before the step); ``rtmr.eval.behaviour`` records with it.
    """

    def rollout(params: RealTimeParams, episode_ids: jax.Array) -> dict[str, jax.Array]:
        root = jax.random.key(EVAL_SEED)
        reset_root, step_root, act_root = jax.random.split(root, 3)
        ids = episode_ids
        reset_keys = jax.vmap(lambda i: jax.random.fold_in(reset_root, i))(ids)
        state = jax.vmap(env.init, in_axes=(0, None))(reset_keys, params)
        obs = jax.vmap(env.observe, in_axes=(0, None))(state, params)
        final = jax.vmap(env.metrics)(state)
        n = ids.shape[0]
        carry0 = (state, obs, jnp.zeros(n, bool), jnp.zeros(n, bool), final)

        def body(carry, t):
            state, obs, done, timed_out, final = carry
            step_keys = jax.vmap(lambda i: jax.random.fold_in(jax.random.fold_in(step_root, i), t))(ids)
            act_keys = jax.vmap(lambda i: jax.random.fold_in(jax.random.fold_in(act_root, i), t))(ids)
            action = act(act_keys, state, obs)
            # Finished episodes keep stepping (their results are frozen) but stop asking for plans.
            action = jnp.where(done, action % env.n_control, action)
            tr = env.batch_transition(step_keys, state, action, params)
            metrics = jax.vmap(env.metrics)(tr.state)
            ended = (tr.terminated | tr.truncated) & ~done
            final = jax.tree.map(lambda m, f: jnp.where(ended, m, f), metrics, final)
            timed_out = timed_out | (ended & tr.truncated & ~tr.terminated)
            step = None if trace is None else {"active": ~done, **trace(act_keys, state, obs, action, tr)}
            obs = jax.vmap(env.observe, in_axes=(0, None))(tr.state, params)
            return (tr.state, obs, done | ended, timed_out, final), step

        (state, _, done, timed_out, final), steps = jax.lax.scan(body, carry0, jnp.arange(num_steps))
        result = {**final, "done": done, "timeout": timed_out.astype(jnp.float32)}
        return result if trace is None else {**result, "steps": steps}

    return jax.jit(rollout)


def evaluate(
    env: RealTimeEnv,
    params: RealTimeParams,
    act: BatchPolicy,
    episodes: int = 2048,
    batch: int = 512,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` evaluation episodes and summarise them.

    Args:
        env, params: the real-time environment and its params (δ as evaluated).
        act: the batched policy, with any method override already applied.
        episodes: how many episodes (the paper: 2048).
        batch: episodes run together (static; the last chunk is padded).
        progress: called with (episodes done, episodes) after each chunk.

    Returns:
        {"summary": {...rates and means...}, "episodes": {name: list per episode}}
    """
    if episodes < 1:
        raise ValueError(f"episodes={episodes} is not allowed: it must be >= 1")
    batch = min(batch, episodes)
    rollout = make_rollout(env, act, _horizon(params))
    chunks = []
    for start in range(0, episodes, batch):
        ids = jnp.arange(start, start + batch, dtype=jnp.int32)
        out = jax.device_get(rollout(params, ids))
        keep = min(batch, episodes - start)
        chunks.append({k: np.asarray(v)[:keep] for k, v in out.items()})
        if progress is not None:
            progress(start + keep, episodes)
    per_episode = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    if not per_episode["done"].all():
        raise RuntimeError("an evaluation episode did not end within the horizon; is 'horizon' the time limit?")
    return {"summary": summarise(per_episode), "episodes": {k: v.tolist() for k, v in per_episode.items()}}


def summarise(per_episode: dict[str, np.ndarray]) -> dict[str, float]:
    """Rates and means over episodes. success + collision + timeout = 1 for the gridworlds."""
    get = lambda name: np.asarray(per_episode.get(name, np.zeros_like(per_episode["success"])), np.float64)  # noqa: E731
    return {
        "episodes": int(len(per_episode["success"])),
        "success_rate": float(get("success").mean()),
        "collision_rate": float(get("collision").mean()),
        "timeout_rate": float(get("timeout").mean()),
        "mean_length": float(get("length").mean()),
        "plans_per_episode": float(get("plans_requested").mean()),
        "plans_delivered_per_episode": float(get("plans_delivered").mean()),
        "plans_discarded_per_episode": float(get("plans_discarded").mean()),
        "mean_return": float(get("return").mean()),
    }
