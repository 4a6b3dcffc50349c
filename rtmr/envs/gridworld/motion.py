"""Random bursts of motion: how the goal (both environments) and the Evade blobs move.

A mover is idle (``remaining == 0``) or in a burst. On each step an idle mover starts a burst with
probability ``prob``: it draws a duration uniformly from ``[min_steps, max_steps]`` and one of the
four axis directions, and it moves on that same step. A mover in a burst moves one unit in its
direction and counts the step, so a burst of duration d moves on exactly d consecutive steps.

A move that would put the mover into a wall (or out of the world) is not made: the mover stays
where it is for that step, the step still counts, and it draws a new random direction for the
rest of the burst. So it never enters a wall, and it does not lean on one for a whole burst.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.interface import MOVES
from rtmr.envs.gridworld.geometry import free_at


@struct.dataclass
class Burst:
    """Movers that move in bursts (one, ``[]``-shaped fields, or K, ``[K]``-shaped)."""

    position: jax.Array  # [..., 2] int32 (x, y) centres, world units
    direction: jax.Array  # [...] int32 in 0..3, index into MOVES (Up, Down, Right, Left)
    remaining: jax.Array  # [...] int32 steps of the current burst still to move; 0 when idle


def uniform_from_bits(bits: jax.Array) -> jax.Array:
    """uint32 random bits -> float32 uniform in [0, 1) (24 bits of resolution)."""
    return (bits >> 8).astype(jnp.float32) * (1.0 / (1 << 24))


def int_from_bits(bits: jax.Array, low: jax.Array | int, high: jax.Array | int) -> jax.Array:
    """uint32 random bits -> int32 uniform in ``[low, high]`` (inclusive).

    Uses ``bits % (high - low + 1)``: for the small ranges drawn here (at most a few thousand) the
    modulo bias is below 1e-6. One ``jax.random.bits`` call feeding several draws compiles and
    runs much faster on CPU than one ``jax.random`` call per draw.
    """
    span = (jnp.asarray(high, jnp.int32) - jnp.asarray(low, jnp.int32) + 1).astype(jnp.uint32)
    return (jnp.asarray(low, jnp.int32) + (bits % span).astype(jnp.int32)).astype(jnp.int32)


def idle(position: jax.Array, bits: jax.Array) -> Burst:
    """Idle movers at ``position`` ([..., 2] int32) heading in random directions (``bits`` [...] uint32)."""
    shape = position.shape[:-1]
    return Burst(
        position=position.astype(jnp.int32),
        direction=int_from_bits(bits, 0, 3).reshape(shape),
        remaining=jnp.zeros(shape, jnp.int32),
    )


def burst_step(
    key: jax.Array,
    movers: Burst,
    free: jax.Array,
    prob: jax.Array,
    min_steps: jax.Array,
    max_steps: jax.Array,
) -> Burst:
    """One step of burst motion, 1 unit per step.

    Args:
        key: randomness for the starts, durations and directions.
        movers: the movers now.
        free: [H + 1, W + 1] bool, where a mover's centre may be (``geometry.footprint_free``).
        prob: [] float32, probability that an idle mover starts a burst this step.
        min_steps, max_steps: [] int32, the burst duration range (inclusive).

    Returns:
        The movers after the step.
    """
    shape = movers.remaining.shape
    bits = jax.random.bits(key, shape + (4,), jnp.uint32)
    start = (movers.remaining == 0) & (uniform_from_bits(bits[..., 0]) < prob)
    duration = int_from_bits(bits[..., 1], min_steps, max_steps)
    direction = jnp.where(start, int_from_bits(bits[..., 2], 0, 3), movers.direction)
    remaining = jnp.where(start, duration, movers.remaining)
    moving = remaining > 0
    target = movers.position + MOVES[direction] * moving[..., None].astype(jnp.int32)
    ok = free_at(free, target)
    blocked = moving & ~ok
    return Burst(
        position=jnp.where(ok[..., None], target, movers.position),
        direction=jnp.where(blocked, int_from_bits(bits[..., 3], 0, 3), direction),
        remaining=jnp.where(moving, remaining - 1, remaining),
    )
