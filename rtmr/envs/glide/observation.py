"""Glide's observation: an egocentric image drawn with ``rtmr.core.raster``, plus the velocity.

The image is ``N × N`` pixels of ``PIXEL`` = 2 world units centred on the agent (the gridworlds'
64 × 64-unit view at the default N = 32), with the gridworlds' five channels in their order:

====  ==================  ==============================================================
 ch   name                content
====  ==================  ==============================================================
 0    obstacles           the disks now (pixel coverage, 2 × 2 samples per pixel)
 1    previous obstacles  the disks one step earlier, drawn in the *current* view
 2    goal                the goal's disk, where it falls inside the view
 3    walls               the border walls; outside the world reads as wall
 4    plan                the plan's waypoints joined by line segments
====  ==================  ==============================================================

Values are uint8 coverage, 0..255. The agent's centre is the image's centre (it is not on the
pixel grid: the view moves with it continuously). The vector is the agent's velocity divided by
``max_speed``, [2] float32 in [-1, 1]: the image shows where things are, not how fast the agent
goes, and with inertia that is half of its state.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core import raster
from rtmr.core.interface import ImageAndVector
from rtmr.core.planner import Plan
from rtmr.envs.glide.types import Arena, GlideParams, GlideState

CHANNELS = ("obstacles", "previous obstacles", "goal", "walls", "plan")
OBSTACLES, PREVIOUS_OBSTACLES, GOAL, WALLS, PLAN = range(5)
#: world units per pixel
PIXEL = 2.0


def wall_boxes(arena: Arena, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """The four wall bands as boxes that extend ``reach`` units beyond the world, so that a view
    reaching outside reads wall there. Returns (centres [4, 2], half sizes [4, 2]) float32."""
    lo, hi, w = -reach, arena.size + reach, arena.wall
    spans = [((lo, w), (lo, hi)), ((arena.size - w, hi), (lo, hi)),  # left, right: (x range, y range)
             ((lo, hi), (lo, w)), ((lo, hi), (arena.size - w, hi))]  # top, bottom
    centres = np.array([[(x0 + x1) / 2, (y0 + y1) / 2] for (x0, x1), (y0, y1) in spans], np.float32)
    halves = np.array([[(x1 - x0) / 2, (y1 - y0) / 2] for (x0, x1), (y0, y1) in spans], np.float32)
    return centres, halves


def view_origin(agent: jax.Array, n: int) -> jax.Array:
    """[2] float32 world (x, y) of the top-left corner of the agent's ``n``-pixel view."""
    return agent - (n / 2) * PIXEL


def in_view(agent: jax.Array, centres: jax.Array, radius: float, n: int) -> jax.Array:
    """[K] bool: a disk of ``radius`` at each of ``centres`` ([K, 2]) reaches into the view."""
    return jnp.all(jnp.abs(centres - agent) < (n / 2) * PIXEL + radius, axis=-1)


def draw(arena: Arena, walls: tuple[np.ndarray, np.ndarray], state: GlideState, plan: Plan, params: GlideParams,
         n: int) -> ImageAndVector:
    """The observation with ``plan`` drawn in.

    Args:
        arena: the static geometry.
        walls: ``wall_boxes(arena, ...)`` reaching at least a view beyond the world.
        state: one environment state.
        plan: the plan to draw (already cut to the part to show).
        params: ``max_speed`` normalises the velocity.
        n: the view's side in pixels (static).

    Returns:
        ``ImageAndVector``: image [n, n, 5] uint8 (``CHANNELS``), vector [2] float32.
    """
    origin = view_origin(state.agent, n)
    everyone = jnp.ones(state.obstacles.position.shape[:1], bool)
    now = raster.disks(state.obstacles.position, arena.obstacle_radius, everyone, origin, PIXEL, n)
    before = raster.disks(state.previous_obstacles, arena.obstacle_radius, everyone, origin, PIXEL, n)
    goal = raster.disks(state.goal.position[None], arena.goal_radius, jnp.ones((1,), bool), origin, PIXEL, n,
                        samples=4)
    centres, halves = walls
    wall = raster.boxes(jnp.asarray(centres), jnp.asarray(halves), jnp.ones((4,), bool), origin, PIXEL, n)
    line = raster.polyline(plan.waypoints, plan.count, origin, PIXEL, n)
    image = raster.to_uint8(jnp.stack([now, before, goal, wall, line], axis=-1))
    return ImageAndVector(image=image, vector=(state.velocity / params.max_speed).astype(jnp.float32))
