"""Evade start states: the blobs (agent and goal starts: ``rtmr.envs.gridworld.generator``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rtmr.envs.gridworld import motion
from rtmr.envs.gridworld.generator import clear_positions
from rtmr.envs.gridworld.motion import Burst


def blob_starts(
    key: jax.Array, agent: jax.Array, blob_cells: jax.Array, num_blobs: int, candidates: int, clearance: jax.Array
) -> Burst:
    """K idle blobs, each the first of ``candidates`` draws from ``blob_cells`` ([F, 2]) at least
    ``clearance`` from ``agent`` (else the farthest)."""
    k, m = num_blobs, candidates
    bits = jax.random.bits(key, (k, m + 1), jnp.uint32)
    return motion.idle(clear_positions(bits[:, :m], blob_cells, agent, clearance), bits[:, m])
