"""Glide's motion: the agent's point mass, the disks' (and the goal's) drift in bursts, and contact.

**The point mass.** A control changes the velocity by at most ``acceleration`` (units/step²):
Up, Down, Right and Left add ``acceleration`` along their axis; Stay brakes, taking
``min(|v|, acceleration)`` off the speed (it stops the agent exactly, never reverses it). The new
velocity is then clipped to ``max_speed`` (scaled back along itself, which is the projection onto
the ball, so the change stays within ``acceleration``), and the agent moves by the new velocity
(semi-implicit Euler): ``v' = clip(v + Δv)``, ``x' = x + v'``.

**Drift in bursts** (the gridworlds' burst motion, ``rtmr.envs.gridworld.motion``, with any
heading). An idle mover starts a burst with probability ``prob`` per step: it draws a duration
uniformly from ``[min_steps, max_steps]`` and a heading uniformly on the circle, and moves on that
same step, ``speed`` units along its heading, so a burst of duration d moves on exactly d
consecutive steps. A move that would take the mover out of its free box (into a wall) is not
made: the mover stays for that step, the step still counts, and it draws a new heading.

**Contact** is checked over the whole step (``closest_approach``): both movers go in straight
lines during a step, so the least distance between two centres during it has a closed form, and
a fast pass through the corner of a disk is not missed.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from rtmr.core.interface import MOVES, STAY
from rtmr.envs.glide.types import Drift

_TINY = 1e-12


def control_delta(action: jax.Array, velocity: jax.Array, acceleration: jax.Array) -> jax.Array:
    """The velocity change a control asks for.

    Args:
        action: [] int32 control (``rtmr.core.interface``: Up, Down, Right, Left, Stay).
        velocity: [2] float32 the agent's velocity now, units/step.
        acceleration: [] float32 units/step².

    Returns:
        [2] float32: ``acceleration`` along the control's axis, or for Stay the brake
        ``-min(|v|, acceleration) · v / |v|``.
    """
    speed = jnp.linalg.norm(velocity)
    brake = -jnp.minimum(speed, acceleration) * velocity / jnp.maximum(speed, _TINY)
    push = acceleration * MOVES[action].astype(jnp.float32)
    return jnp.where(action == STAY, brake, push)


def limit_speed(velocity: jax.Array, max_speed: jax.Array) -> jax.Array:
    """[..., 2] velocities scaled back to at most ``max_speed`` along themselves."""
    speed = jnp.linalg.norm(velocity, axis=-1, keepdims=True)
    return velocity * jnp.minimum(1.0, max_speed / jnp.maximum(speed, _TINY))


def glide(position: jax.Array, velocity: jax.Array, delta: jax.Array, max_speed: jax.Array
          ) -> tuple[jax.Array, jax.Array]:
    """One step of the point mass: ``v' = limit_speed(v + delta)``, ``x' = x + v'``.

    Args:
        position, velocity, delta: [..., 2] float32 (units, units/step, units/step).
        max_speed: [] float32.

    Returns:
        (position', velocity'), each [..., 2] float32.
    """
    velocity = limit_speed(velocity + delta, max_speed)
    return position + velocity, velocity


def drift_velocity(movers: Drift, speed: jax.Array) -> jax.Array:
    """[..., 2] float32: the velocity each mover goes on with (its burst's; zero when idle), the
    constant-velocity model the planner extrapolates."""
    return speed * movers.heading * (movers.remaining > 0)[..., None].astype(jnp.float32)


def heading_of(angle: jax.Array) -> jax.Array:
    """[...] angles (radians) -> [..., 2] unit vectors."""
    return jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)


def drift_step(
    key: jax.Array,
    movers: Drift,
    low: float,
    high: float,
    speed: jax.Array,
    prob: jax.Array,
    min_steps: jax.Array,
    max_steps: jax.Array,
) -> Drift:
    """One step of burst motion (module docstring).

    Args:
        key: randomness for the starts, durations and headings.
        movers: the movers now.
        low, high: the free box of the movers' centres on both axes (static; ``Arena.free_box``).
        speed: [] float32 units/step in a burst.
        prob: [] float32 probability that an idle mover starts a burst this step.
        min_steps, max_steps: [] int32 the burst duration range (inclusive).

    Returns:
        The movers after the step.
    """
    shape = movers.remaining.shape
    u = jax.random.uniform(key, shape + (4,))
    start = (movers.remaining == 0) & (u[..., 0] < prob)
    span = (max_steps - min_steps + 1).astype(jnp.float32)
    duration = jnp.minimum(min_steps + jnp.floor(u[..., 1] * span).astype(jnp.int32), max_steps)
    heading = jnp.where(start[..., None], heading_of(2 * math.pi * u[..., 2]), movers.heading)
    remaining = jnp.where(start, duration, movers.remaining)
    moving = remaining > 0
    target = movers.position + speed * heading * moving[..., None].astype(jnp.float32)
    ok = jnp.all((target >= low) & (target <= high), axis=-1)
    blocked = moving & ~ok
    return Drift(
        position=jnp.where(ok[..., None], target, movers.position),
        heading=jnp.where(blocked[..., None], heading_of(2 * math.pi * u[..., 3]), heading),
        remaining=jnp.where(moving, remaining - 1, remaining).astype(jnp.int32),
    )


def closest_approach(a0: jax.Array, a1: jax.Array, b0: jax.Array, b1: jax.Array) -> jax.Array:
    """The least distance between two centres that move in straight lines over one step.

    Args:
        a0, a1: [..., 2] the first mover before and after the step.
        b0, b1: [..., 2] the second mover before and after (broadcast against the first).

    Returns:
        [...] float32, ``min over s in [0, 1] of |(a0 - b0) + s · ((a1 - a0) - (b1 - b0))|``.
    """
    r0 = a0 - b0
    dr = (a1 - a0) - (b1 - b0)
    s = jnp.clip(-jnp.sum(r0 * dr, axis=-1) / jnp.maximum(jnp.sum(dr * dr, axis=-1), _TINY), 0.0, 1.0)
    return jnp.linalg.norm(r0 + s[..., None] * dr, axis=-1)


def inside(position: jax.Array, low: float, high: float) -> jax.Array:
    """[...] bool: a centre at ``position`` ([..., 2]) lies in the free box (touching counts as in)."""
    return jnp.all((position >= low) & (position <= high), axis=-1)
