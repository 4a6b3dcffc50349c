"""Hand-made state edits for testing Glide (``rtmr.envs.glide``)."""

from __future__ import annotations

import jax.numpy as jnp

from rtmr.envs.glide.types import Drift

#: Settings under which only the agent and the disks change anything: a still goal, still disks, no progress term.
QUIET = dict(goal_move_prob=0.0, obstacle_move_prob=0.0, progress_weight=0.0)


def still(positions) -> Drift:
    """Idle movers at ``positions`` ([2] or [K, 2], world units)."""
    p = jnp.asarray(positions, jnp.float32)
    return Drift(position=p, heading=jnp.zeros_like(p).at[..., 0].set(1.0),
                 remaining=jnp.zeros(p.shape[:-1], jnp.int32))


def place(state, agent=None, velocity=None, goal=None, disks=None):
    """``state`` with the agent, its velocity, the goal (idle) or the disks (a ``Drift``, or positions:
    idle) replaced; the previous disks are set to the new ones."""
    if agent is not None:
        state = state.replace(agent=jnp.asarray(agent, jnp.float32))
    if velocity is not None:
        state = state.replace(velocity=jnp.asarray(velocity, jnp.float32))
    if goal is not None:
        state = state.replace(goal=still(goal))
    if disks is not None:
        disks = disks if isinstance(disks, Drift) else still(disks)
        state = state.replace(obstacles=disks, previous_obstacles=disks.position)
    return state
