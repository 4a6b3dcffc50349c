"""Control rules that scripted policies share (``rtmr.agents.scripted``, ``rtmr.agents.standins``,
the demo): which of the five controls moves an agent towards a point or along a plan, by position,
one grid move at a time."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rtmr.core.interface import DOWN, LEFT, RIGHT, STAY, UP
from rtmr.core.planner import Plan


def nearest_waypoint(plan: Plan, position: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(squared distances [capacity] float32 from ``position`` [2] to every waypoint, the index []
    of the nearest valid one)."""
    d = jnp.sum((plan.waypoints - position) ** 2, axis=-1)
    valid = jnp.arange(plan.capacity) < plan.count
    return d, jnp.argmin(jnp.where(valid, d, jnp.inf))


def axis_move(delta: jax.Array) -> jax.Array:
    """[] the move along the larger of the offset ``delta``'s [2] axes (x on ties)."""
    horizontal = jnp.abs(delta[0]) >= jnp.abs(delta[1])
    return jnp.where(horizontal, jnp.where(delta[0] > 0, RIGHT, LEFT), jnp.where(delta[1] > 0, DOWN, UP))


def follow_plan_control(plan: Plan, position: jax.Array, reach: float = 0.5) -> jax.Array:
    """The control action that moves from ``position`` towards the next waypoint of ``plan``.

    The next waypoint is the one after the valid waypoint nearest ``position``; the move is along
    the axis with the larger offset. Stay when the plan is empty or already at its end.

    Args:
        plan: p, waypoints in the same units as ``position``.
        position: [2] (x, y).
        reach: distance under which a waypoint counts as reached.

    Returns:
        [] int32 control action.
    """
    pos = position.astype(jnp.float32)
    d, nearest = nearest_waypoint(plan, pos)
    nxt = jnp.minimum(nearest + 1, jnp.maximum(plan.count - 1, 0))
    target = jnp.where(d[nearest] <= reach**2, plan.waypoints[nxt], plan.waypoints[nearest])
    delta = target - pos
    idle = (plan.count == 0) | (jnp.max(jnp.abs(delta)) <= reach)
    return jnp.where(idle, STAY, axis_move(delta)).astype(jnp.int32)


def toward(position: jax.Array, target: jax.Array) -> jax.Array:
    """[] int32 control moving from ``position`` towards ``target`` along the larger offset."""
    delta = (target - position).astype(jnp.float32)
    return jnp.where(jnp.max(jnp.abs(delta)) < 1.0, STAY, axis_move(delta)).astype(jnp.int32)
