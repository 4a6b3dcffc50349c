"""Evade (paper, Section 6.1): a large open area, a moving goal and 20 large randomly moving blobs.

Observation: [N, N, 5] uint8 egocentric image (obstacles, previous obstacles, goal, walls, plan).
Action: the five controls (Up, Down, Right, Left, Stay), 2 units per step.
Obstacles: K disks of radius 6 that move in random bursts (``rtmr.envs.gridworld.motion``): an
idle blob starts with probability ``obstacle_move_prob`` per step, for 5-20 steps, 1 unit per
step in one of the four axis directions, never into the boundary walls. Blobs may overlap each
other and the goal.
Reward, termination and truncation: ``rtmr.envs.gridworld.env``; planner: ``rtmr.envs.gridworld.lattice``;
start states: ``rtmr.envs.gridworld.generator`` and this package's ``generator``; settings: ``EvadeConfig``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rtmr.core.validation import check_int, check_number, ordered, require
from rtmr.envs.evade.generator import blob_starts
from rtmr.envs.gridworld import geometry, motion
from rtmr.envs.gridworld.env import GridWorld
from rtmr.envs.gridworld.geometry import CELL
from rtmr.envs.gridworld.motion import Burst
from rtmr.envs.gridworld.types import GridWorldConfig, GridWorldParams, GridWorldState

#: blob radius, world units (Table 4)
BLOB_RADIUS = 6.0


def open_layout(size: int = 160) -> tuple[str, ...]:
    """A ``size × size``-unit open area enclosed by one cell (2 units) of wall."""
    cells = size // CELL
    walls = np.zeros((cells, cells), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return geometry.layout_text(walls)


@struct.dataclass
class EvadeParams(GridWorldParams):
    """``GridWorldParams`` plus the blobs' bursts: the fields of ``EvadeConfig``."""

    obstacle_move_prob: jax.Array  # [] float32
    obstacle_move_min: jax.Array  # [] int32
    obstacle_move_max: jax.Array  # [] int32


@dataclasses.dataclass(frozen=True)
class EvadeConfig(GridWorldConfig):
    """Evade's tunable settings: ``GridWorldConfig`` with Evade's goal bursts, plus the blobs'."""

    params_class = EvadeParams

    goal_move_min: int = 5
    """Shortest goal burst, steps (Table 4: 5)."""
    goal_move_max: int = 10
    """Longest goal burst, steps, >= ``goal_move_min`` (Table 4: 10)."""
    obstacle_move_prob: float = 0.25
    """P(an idle blob starts a burst) per step (Table 4: 0.25)."""
    obstacle_move_min: int = 5
    """Shortest blob burst, steps (Table 4: 5)."""
    obstacle_move_max: int = 20
    """Longest blob burst, steps, >= ``obstacle_move_min`` (Table 4: 20)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set("obstacle_move_prob", check_number("obstacle_move_prob", self.obstacle_move_prob, 0.0, 1.0))
        self._set("obstacle_move_min", check_int("obstacle_move_min", self.obstacle_move_min, 1))
        self._set("obstacle_move_max", check_int("obstacle_move_max", self.obstacle_move_max, 1))
        ordered(self, "obstacle_move_min", "obstacle_move_max")


class Evade(GridWorld):
    """The Evade environment; see the module docstring."""

    obstacle_kind = "disk"
    obstacle_size = BLOB_RADIUS
    config_class = EvadeConfig

    def __init__(
        self,
        layout: tuple[str, ...] | None = None,
        num_obstacles: int = 20,
        view_size: int = 32,
        plan_capacity: int = 256,
        plan_resolution: int = 2,
        start_candidates: int = 64,
        plan_view: str = "line",
    ):
        """
        Args:
            layout: walls as text rows, one character per 2 × 2-unit cell, ``'#'`` a wall; None is
                the paper's 160 × 160 open area with boundary walls.
            num_obstacles: K blobs.
            view_size, plan_capacity, plan_resolution, start_candidates, plan_view: see ``GridWorld``.
        """
        walls = geometry.parse_layout(open_layout() if layout is None else layout)
        super().__init__(walls, num_obstacles, view_size, plan_capacity, plan_resolution, start_candidates, plan_view)
        blob_free = geometry.footprint_free(geometry.unit_walls(walls), geometry.disk_footprint(BLOB_RADIUS))
        cells = geometry.positions(blob_free)
        require(len(cells) >= 1 or num_obstacles == 0, "layout", layout, f"room for a blob of radius {BLOB_RADIUS}")
        self.blob_free = jnp.asarray(blob_free)  # [H + 1, W + 1] bool, where a blob centre may be
        self.blob_cells = jnp.asarray(cells if len(cells) else np.zeros((1, 2), np.int32))  # [Fb, 2]

    def init_obstacles(self, key: jax.Array, agent: jax.Array, params: EvadeParams) -> Burst:
        """Idle blobs, each the first of ``start_candidates`` free draws clear of the agent."""
        return blob_starts(key, agent, self.blob_cells, self.num_obstacles, self.start_candidates,
                           params.obstacle_clearance)

    def move_obstacles(self, key: jax.Array, obstacles: Burst, params: EvadeParams) -> Burst:
        return motion.burst_step(
            key, obstacles, self.blob_free, params.obstacle_move_prob, params.obstacle_move_min, params.obstacle_move_max
        )


EvadeState = GridWorldState
