"""Warehouse start states: the robots (agent and goal starts: ``rtmr.envs.gridworld.generator``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rtmr.envs.gridworld.generator import clear_positions
from rtmr.envs.gridworld.motion import int_from_bits
from rtmr.envs.warehouse.robots import Robots


def robot_starts(
    key: jax.Array,
    agent: jax.Array,
    road_cells: jax.Array,
    num_stations: int,
    num_robots: int,
    candidates: int,
    clearance: jax.Array,
) -> Robots:
    """K robots on the lanes, each the first of ``candidates`` draws from ``road_cells`` ([R, 2])
    at least ``clearance`` from ``agent`` (else the farthest), with a random destination among
    ``num_stations`` and a random heading."""
    k, m = num_robots, candidates
    bits = jax.random.bits(key, (k, m + 2), jnp.uint32)
    return Robots(
        position=clear_positions(bits[:, :m], road_cells, agent, clearance),
        destination=int_from_bits(bits[:, m], 0, num_stations - 1),
        direction=int_from_bits(bits[:, m + 1], 0, 3),
    )
