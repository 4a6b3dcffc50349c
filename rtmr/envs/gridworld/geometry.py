"""Geometry shared by the gridworlds: layouts, footprint tables, overlap tests.

World coordinates are units, image-style: x grows to the right, y downwards. Walls live on a grid
of ``CELL`` × ``CELL``-unit cells (``walls[j, i]`` covers ``x in [CELL*i, CELL*(i+1))``); the
observation uses one pixel per wall cell, so a wall crop is the observation's wall channel.

Every moving thing has an integer centre. Static collision with walls is a table lookup: at
construction, ``footprint_free`` computes for every integer centre whether a shape placed there
overlaps no wall and stays inside the world, so a move in the hot path is one gather.

Overlap is strict: shapes that only touch along an edge do not overlap.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.validation import require

#: world units per wall cell, per observation pixel and per planner node
CELL = 2
#: half the side of the agent's and the goal's squares (they are 4 × 4 units)
AGENT_HALF = 2
GOAL_HALF = 2
#: world units the agent moves per step
AGENT_SPEED = 2


def parse_layout(layout: tuple[str, ...] | list[str]) -> np.ndarray:
    """Walls from text rows, one character per ``CELL`` × ``CELL`` cell, ``'#'`` a wall.

    Returns:
        [H_cells, W_cells] bool.
    """
    rows = list(layout)
    require(len(rows) >= 2, "layout", layout, "at least 2 rows of text")
    widths = {len(r) for r in rows}
    require(len(widths) == 1 and min(widths) >= 2, "layout", layout, "rows of one common length >= 2")
    return np.array([[c == "#" for c in r] for r in rows], dtype=bool)


def layout_text(walls: np.ndarray) -> tuple[str, ...]:
    """The inverse of ``parse_layout``."""
    return tuple("".join("#" if w else "." for w in row) for row in walls)


def unit_walls(walls: np.ndarray) -> np.ndarray:
    """[H_cells, W_cells] cell walls -> [H, W] walls at one unit per element."""
    return np.kron(walls.astype(np.uint8), np.ones((CELL, CELL), np.uint8)).astype(bool)


def box_footprint(half: int) -> np.ndarray:
    """[P, 2] (dx, dy) offsets of the unit squares a 2·half-sided box at an integer centre overlaps."""
    offsets = np.arange(-half, half)
    return np.stack(np.meshgrid(offsets, offsets, indexing="xy"), axis=-1).reshape(-1, 2)


def disk_footprint(radius: float) -> np.ndarray:
    """[P, 2] offsets of the unit squares an open disk of ``radius`` at an integer centre overlaps.

    Unit square ``[o, o + 1)`` along one axis is at distance 0 from the centre for o in {-1, 0},
    ``o`` for o > 0 and ``-(o + 1)`` for o < -1.
    """
    reach = int(np.ceil(radius)) + 1
    o = np.arange(-reach, reach + 1)
    gap = np.where(o > 0, o, np.where(o < -1, -(o + 1), 0)).astype(np.float64)
    gx, gy = np.meshgrid(gap, gap, indexing="xy")
    ox, oy = np.meshgrid(o, o, indexing="xy")
    inside = gx**2 + gy**2 < radius**2
    return np.stack([ox[inside], oy[inside]], axis=-1)


def footprint_free(walls_units: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Whether a shape overlaps no wall and no outside, for every integer centre.

    Args:
        walls_units: [H, W] bool walls at unit resolution.
        footprint: [P, 2] (dx, dy) unit-square offsets the shape covers at centre (0, 0).

    Returns:
        [H + 1, W + 1] bool indexed [y, x] by integer centres 0..H, 0..W.
    """
    h, w = walls_units.shape
    pad = int(np.abs(footprint).max()) + 1
    blocked = np.pad(walls_units, pad, constant_values=True)  # outside the world is a wall
    free = np.ones((h + 1, w + 1), bool)
    for dx, dy in footprint:
        # centre (x, y) covers unit square (x + dx, y + dy) -> padded index + pad
        free &= ~blocked[pad + dy : pad + dy + h + 1, pad + dx : pad + dx + w + 1]
    return free


def free_at(table: jax.Array, position: jax.Array) -> jax.Array:
    """Look ``position`` up in a ``footprint_free`` table; outside the table is not free.

    Args:
        table: [H + 1, W + 1] bool.
        position: [..., 2] int32 (x, y) centres.

    Returns:
        [...] bool.
    """
    h, w = table.shape
    x, y = position[..., 0], position[..., 1]
    inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
    return inside & table[jnp.clip(y, 0, h - 1), jnp.clip(x, 0, w - 1)]


def boxes_overlap(a: jax.Array, b: jax.Array, reach: float | jax.Array) -> jax.Array:
    """Whether axis-aligned boxes centred at ``a`` and ``b`` overlap.

    Args:
        a, b: [..., 2] centres (broadcast).
        reach: the sum of the two half sides (plus any margin).

    Returns:
        [...] bool, ``|a - b| < reach`` on both axes.
    """
    d = jnp.abs(a - b)
    return (d[..., 0] < reach) & (d[..., 1] < reach)


def box_disk_overlap(box: jax.Array, half: float, disk: jax.Array, radius: float | jax.Array) -> jax.Array:
    """Whether a box of half side ``half`` at ``box`` overlaps an open disk at ``disk``.

    Args:
        box, disk: [..., 2] centres (broadcast).

    Returns:
        [...] bool, the box's nearest point to the disk centre is closer than ``radius``.
    """
    gap = jnp.maximum(jnp.abs(box - disk).astype(jnp.float32) - half, 0.0)
    return jnp.sum(gap**2, axis=-1) < jnp.asarray(radius, jnp.float32) ** 2


def positions(table: np.ndarray, step: int = 1) -> np.ndarray:
    """[F, 2] int32 (x, y) of the free centres of a ``footprint_free`` table on a ``step`` lattice."""
    ys, xs = np.nonzero(table)
    keep = (xs % step == 0) & (ys % step == 0)
    return np.stack([xs[keep], ys[keep]], axis=-1).astype(np.int32)
