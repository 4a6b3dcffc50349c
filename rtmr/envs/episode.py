"""What the episodes of rtmr's worlds with goals and collisions share (Warehouse, Evade, Glide):
where a start state puts the goal and the obstacles (far enough from the agent), how a step's
outcome becomes R_e, the counters a start state holds, and the metrics read from them.

R_e on a step: ``success_reward`` on success, ``collision_reward`` on collision, plus the progress
term, less the collision refund: with ``collision_refund = c`` a collision also gives back ``c``
times the episode's net positive progress so far (``docs/environments.md``).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp


def pick_far(candidates: jax.Array, anchor: jax.Array, distance: jax.Array) -> jax.Array:
    """The first of ``candidates`` ([M, 2]) at least ``distance`` from ``anchor`` ([2]), else the
    farthest. Returns [2]."""
    d = jnp.linalg.norm((candidates - anchor).astype(jnp.float32), axis=-1)
    ok = d >= distance
    return candidates[jnp.where(jnp.any(ok), jnp.argmax(ok), jnp.argmax(d))]


def pick_clear(candidates: jax.Array, anchor: jax.Array, distance: jax.Array) -> jax.Array:
    """Per row of ``candidates`` ([K, M, 2]): the first at least ``distance`` from ``anchor``, else
    the farthest. Returns [K, 2]."""
    return jax.vmap(pick_far, in_axes=(0, None, None))(candidates, anchor, distance)


def outcome_reward(success: jax.Array, collision: jax.Array, progress: jax.Array, episode_progress: jax.Array,
                   params: Any) -> tuple[jax.Array, jax.Array]:
    """R_e of one step and the episode's progress after it.

    Args:
        success, collision: [] bool, how the step ended the episode (at most one is true).
        progress: [] float32, this step's progress term.
        episode_progress: [] float32, the episode's progress before this step.
        params: with ``success_reward``, ``collision_reward`` and ``collision_refund``.

    Returns:
        (reward [] float32, episode_progress [] float32 including this step's).
    """
    episode_progress = episode_progress + progress
    refund = jnp.where(collision, params.collision_refund * jnp.maximum(episode_progress, 0.0), 0.0)
    reward = (jnp.where(success, params.success_reward, 0.0) + jnp.where(collision, params.collision_reward, 0.0)
              + progress - refund).astype(jnp.float32)
    return reward, episode_progress


def step_counters(state: Any, t: jax.Array, success: jax.Array, collision: jax.Array, timeout: jax.Array,
                  progress: jax.Array, params: Any) -> tuple[jax.Array, dict[str, jax.Array]]:
    """R_e of one step from ``state`` and the per-episode fields of the state after it (``t``, the
    step count after it, as given; success, collision, timeout, episode_return, episode_progress),
    as ``outcome_reward`` counts them."""
    reward, episode_progress = outcome_reward(success, collision, progress, state.episode_progress, params)
    return reward, {"t": t, "success": success, "collision": collision, "timeout": timeout,
                    "episode_return": state.episode_return + reward, "episode_progress": episode_progress}


def start_counters() -> dict[str, jax.Array]:
    """The per-episode fields of a start state: t, success, collision, timeout, episode_return,
    episode_progress, all zero."""
    false = jnp.zeros((), bool)
    return {"t": jnp.zeros((), jnp.int32), "success": false, "collision": false, "timeout": false,
            "episode_return": jnp.zeros((), jnp.float32), "episode_progress": jnp.zeros((), jnp.float32)}


def metrics(state: Any) -> dict[str, jax.Array]:
    """``success``, ``collision``, ``timeout``, ``length``, ``return`` of the state's episode so
    far ([] float32 each; on its last step, the episode's)."""
    return {
        "success": state.success.astype(jnp.float32),
        "collision": state.collision.astype(jnp.float32),
        "timeout": state.timeout.astype(jnp.float32),
        "length": state.t.astype(jnp.float32),
        "return": state.episode_return,
    }
