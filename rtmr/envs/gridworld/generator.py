"""Start states of the gridworlds: where the agent, the goal and the obstacles begin an episode.

``start_state`` draws the agent uniformly among the free agent positions on the 2-unit lattice and
the goal as the first of ``candidates`` draws at least ``start_distance`` away (else the farthest
draw), idle; the environment's ``init_obstacles`` hook places the obstacles, each the first of its
draws at least ``obstacle_clearance`` from the agent (``clear_positions``). Every draw comes from
one block of random bits per start, so a start costs a fixed, small amount of work.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from rtmr.envs import episode
from rtmr.envs.gridworld import motion
from rtmr.envs.gridworld.types import GridWorldParams, GridWorldState


def start_state(
    key: jax.Array,
    cells: jax.Array,
    candidates: int,
    params: GridWorldParams,
    init_obstacles: Callable[[jax.Array, jax.Array, Any], Any],
) -> GridWorldState:
    """A fresh episode's state.

    Args:
        key: randomness of the start.
        cells: [F, 2] int32 free agent (and goal) positions to draw from.
        candidates: M, goal draws (static).
        params: the environment's params (``start_distance`` is read; all are passed on).
        init_obstacles: ``(key, agent [2] int32, params) -> obstacle state`` clear of the agent.
    """
    key_starts, key_obstacles = jax.random.split(key)
    n_starts = cells.shape[0]
    m = candidates
    bits = jax.random.bits(key_starts, (m + 2,), jnp.uint32)
    agent = cells[motion.int_from_bits(bits[0], 0, n_starts - 1)]
    goal = episode.pick_far(cells[motion.int_from_bits(bits[1 : m + 1], 0, n_starts - 1)], agent, params.start_distance)
    obstacles = init_obstacles(key_obstacles, agent, params)
    return GridWorldState(
        agent=agent,
        goal=motion.idle(goal, bits[m + 1]),
        obstacles=obstacles,
        previous_obstacles=obstacles.position,
        **episode.start_counters(),
    )


def clear_positions(bits: jax.Array, cells: jax.Array, anchor: jax.Array, distance: jax.Array) -> jax.Array:
    """K obstacle centres, [K, 2] int32: per row of ``bits`` ([K, M] uint32) M draws from ``cells``
    ([F, 2]), of which the first at least ``distance`` from ``anchor`` (else the farthest)."""
    draws = motion.int_from_bits(bits, 0, cells.shape[0] - 1)
    return episode.pick_clear(cells[draws], anchor, distance).reshape(bits.shape[0], 2)
