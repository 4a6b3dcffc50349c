"""Glide's start states: where the agent, the goal and the disks begin an episode.

Every centre is drawn uniformly in the box where a disk fits (``Arena.free_box`` of the disks'
radius, so the agent starts at least 4 units from a wall). The agent starts at rest; the goal is
the first of ``candidates`` draws at least ``start_distance`` from the agent (else the farthest
draw); each disk is the first of its ``candidates`` draws at least ``obstacle_clearance`` from
the agent (else the farthest), as in the gridworlds (``rtmr.envs.gridworld.generator``). Goal and
disks start idle. A fixed number of draws, no loops.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from rtmr.envs import episode
from rtmr.envs.glide.dynamics import heading_of
from rtmr.envs.glide.types import Arena, Drift, GlideParams, GlideState


def idle(position: jax.Array, angle: jax.Array) -> Drift:
    """Idle movers at ``position`` ([..., 2]) heading at ``angle`` ([...], radians)."""
    return Drift(position=position, heading=heading_of(angle),
                 remaining=jnp.zeros(position.shape[:-1], jnp.int32))


def start_state(key: jax.Array, arena: Arena, num_obstacles: int, candidates: int, params: GlideParams
                ) -> GlideState:
    """A fresh episode's state (module docstring).

    Args:
        key: randomness of the start.
        arena: the static geometry.
        num_obstacles: K disks (static).
        candidates: M draws per goal and per disk (static).
        params: ``start_distance`` and ``obstacle_clearance`` are read.
    """
    key_agent, key_goal, key_disks, key_angles, key_seed = jax.random.split(key, 5)
    low, high = arena.free_box(arena.obstacle_radius)
    agent = jax.random.uniform(key_agent, (2,), minval=low, maxval=high)
    goal = episode.pick_far(jax.random.uniform(key_goal, (candidates, 2), minval=low, maxval=high), agent,
                            params.start_distance)
    draws = jax.random.uniform(key_disks, (num_obstacles, candidates, 2), minval=low, maxval=high)
    disks = episode.pick_clear(draws, agent, params.obstacle_clearance)
    disks = disks.reshape(num_obstacles, 2)  # also for K = 0
    angles = 2 * math.pi * jax.random.uniform(key_angles, (num_obstacles + 1,))
    obstacles = idle(disks, angles[1:])
    return GlideState(
        agent=agent,
        velocity=jnp.zeros((2,), jnp.float32),
        goal=idle(goal, angles[0]),
        obstacles=obstacles,
        previous_obstacles=obstacles.position,
        seed=jax.random.bits(key_seed, (), jnp.uint32),
        **episode.start_counters(),
    )
