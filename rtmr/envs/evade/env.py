"""Evade (paper, Section 6.1): a large open area, a moving goal and 20 large randomly moving blobs.

Observation: [N, N, 5] uint8 egocentric image (obstacles, previous obstacles, goal, walls, plan).
Action: the five controls (Up, Down, Right, Left, Stay), 2 units per step.
Obstacles: K disks of radius 6 that move in random bursts (``rtmr.envs.gridworld.motion``): an
idle blob starts with probability ``obstacle_move_prob`` per step, for 5-20 steps, 1 unit per
step in one of the four axis directions, never into the boundary walls. Blobs may overlap each
other and the goal.
Reward, termination, truncation and planner: ``rtmr.envs.gridworld.env``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rtmr.envs.gridworld import geometry, motion
from rtmr.envs.gridworld.env import GridWorld, check_float, check_int, pick_clear, shared_params
from rtmr.envs.gridworld.geometry import CELL
from rtmr.envs.gridworld.motion import Burst
from rtmr.envs.gridworld.types import GridWorldParams, GridWorldState
from rtmr.core.validation import require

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
    """``GridWorldParams`` plus the blobs' bursts (Table 4)."""

    obstacle_move_prob: jax.Array  # [] float32, P(an idle blob starts moving) per step
    obstacle_move_min: jax.Array  # [] int32, shortest blob burst, steps
    obstacle_move_max: jax.Array  # [] int32, longest blob burst, steps


class Evade(GridWorld):
    """The Evade environment; see the module docstring."""

    obstacle_kind = "disk"
    obstacle_size = BLOB_RADIUS

    def __init__(
        self,
        layout: tuple[str, ...] | None = None,
        num_obstacles: int = 20,
        view_size: int = 32,
        plan_capacity: int = 256,
        plan_resolution: int = 2,
        start_candidates: int = 64,
    ):
        """
        Args:
            layout: walls as text rows, one character per 2 × 2-unit cell, ``'#'`` a wall; None is
                the paper's 160 × 160 open area with boundary walls.
            num_obstacles: K blobs.
            view_size: N, observation side in pixels (2 units each).
            plan_capacity: most waypoints a plan holds.
            plan_resolution: planner lattice spacing in units (2 or 4).
            start_candidates: candidate positions drawn per start position at reset.
        """
        walls = geometry.parse_layout(open_layout() if layout is None else layout)
        super().__init__(walls, num_obstacles, view_size, plan_capacity, plan_resolution, start_candidates)
        blob_free = geometry.footprint_free(geometry.unit_walls(walls), geometry.disk_footprint(BLOB_RADIUS))
        cells = geometry.positions(blob_free)
        require(len(cells) >= 1 or num_obstacles == 0, "layout", layout, f"room for a blob of radius {BLOB_RADIUS}")
        self.blob_free = jnp.asarray(blob_free)  # [H + 1, W + 1] bool, where a blob centre may be
        self.blob_cells = jnp.asarray(cells if len(cells) else np.zeros((1, 2), np.int32))  # [Fb, 2]

    def default_params(
        self,
        horizon: int = 500,
        goal_move_prob: float = 0.25,
        goal_move_min: int = 5,
        goal_move_max: int = 10,
        obstacle_move_prob: float = 0.25,
        obstacle_move_min: int = 5,
        obstacle_move_max: int = 20,
        success_reward: float = 1.0,
        collision_reward: float = -1.0,
        progress_weight: float = 4.0,
        start_distance: float = 48.0,
        obstacle_clearance: float = 16.0,
        plan_margin: int = 2,
    ) -> EvadeParams:
        """Validated params; the defaults are the paper's (Table 4) where it gives them."""
        shared = shared_params(
            horizon=horizon,
            goal_move_prob=goal_move_prob,
            goal_move_min=goal_move_min,
            goal_move_max=goal_move_max,
            success_reward=success_reward,
            collision_reward=collision_reward,
            progress_weight=progress_weight,
            start_distance=start_distance,
            obstacle_clearance=obstacle_clearance,
            plan_margin=plan_margin,
        )
        move_prob = check_float("obstacle_move_prob", obstacle_move_prob, 0.0, 1.0)
        move_min = check_int("obstacle_move_min", obstacle_move_min, 1)
        move_max = check_int("obstacle_move_max", obstacle_move_max, 1)
        require(obstacle_move_max >= obstacle_move_min, "obstacle_move_max", obstacle_move_max,
                f"an integer >= obstacle_move_min ({obstacle_move_min})")
        return EvadeParams(**shared, obstacle_move_prob=move_prob, obstacle_move_min=move_min, obstacle_move_max=move_max)

    def init_obstacles(self, key: jax.Array, agent: jax.Array, params: EvadeParams) -> Burst:
        """Idle blobs, each the first of ``start_candidates`` free draws clear of the agent."""
        k, m = self.num_obstacles, self.start_candidates
        bits = jax.random.bits(key, (k, m + 1), jnp.uint32)
        draws = motion.int_from_bits(bits[:, :m], 0, self.blob_cells.shape[0] - 1)
        positions = pick_clear(self.blob_cells[draws], agent, params.obstacle_clearance)
        return motion.idle(positions.reshape(k, 2), bits[:, m])

    def move_obstacles(self, key: jax.Array, obstacles: Burst, params: EvadeParams) -> Burst:
        return motion.burst_step(
            key, obstacles, self.blob_free, params.obstacle_move_prob, params.obstacle_move_min, params.obstacle_move_max
        )


EvadeState = GridWorldState
