"""The warehouse robots: agent-sized squares driving between stations along the lanes.

Each robot has a destination station and keeps moving 1 unit per step along a shortest lane
route to it (Table 4: movement is continuous). Where several moves are on a shortest route it
keeps its current heading if it can (so it drives straight and turns at crossings), otherwise it
picks one of them at random. On arriving it draws a new station, different from the one it is
at, and drives on in the same step. Robots ignore each other (they may overlap) and the agent
(a robot that reaches the agent is a collision).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.interface import MOVES
from rtmr.envs.gridworld.motion import int_from_bits, uniform_from_bits


@struct.dataclass
class Robots:
    """K warehouse robots."""

    position: jax.Array  # [K, 2] int32 (x, y) centres on the lanes, world units
    destination: jax.Array  # [K] int32 station index
    direction: jax.Array  # [K] int32 in 0..3, the latest heading (index into MOVES)


def robots_step(
    key: jax.Array,
    robots: Robots,
    stations: jax.Array,
    road_index: jax.Array,
    route_bits: jax.Array,
) -> Robots:
    """Move every robot one unit along its route.

    Args:
        key: randomness for new destinations and route choices.
        robots: the robots now.
        stations: [D, 2] int32 station positions (D >= 2).
        road_index: [H + 1, W + 1] int32 lane node of each position (-1 off the lanes).
        route_bits: [D, R] uint8, bit i: move i leads along a shortest route to station d.

    Returns:
        The robots one step later.
    """
    k = robots.position.shape[0]
    d = stations.shape[0]
    bits = jax.random.bits(key, (k, 5), jnp.uint32)
    arrived = jnp.all(robots.position == stations[robots.destination], axis=-1)
    other = (robots.destination + 1 + int_from_bits(bits[:, 0], 0, d - 2)) % d
    destination = jnp.where(arrived, other, robots.destination).astype(jnp.int32)

    node = road_index[robots.position[:, 1], robots.position[:, 0]]
    route = route_bits[destination, jnp.maximum(node, 0)]  # [K]
    allowed = ((route[:, None] >> jnp.arange(4, dtype=jnp.uint8)) & 1).astype(bool)  # [K, 4]
    allowed &= (node >= 0)[:, None]
    keep = jnp.take_along_axis(allowed, robots.direction[:, None], axis=1)[:, 0]
    # a uniformly random allowed move: the allowed one with the largest random priority
    turn = jnp.argmax(jnp.where(allowed, uniform_from_bits(bits[:, 1:]), -1.0), axis=-1).astype(jnp.int32)
    direction = jnp.where(keep, robots.direction, turn)
    moving = jnp.any(allowed, axis=-1)
    direction = jnp.where(moving, direction, robots.direction)
    position = robots.position + MOVES[direction] * moving[:, None].astype(jnp.int32)
    return Robots(position=position, destination=destination, direction=direction)
