"""Warehouse (paper, Section 6.1): a warehouse floor shared with 20 robots doing their own tasks.

Observation: [N, N, 5] uint8 egocentric image (obstacles, previous obstacles, goal, walls, plan).
Action: the five controls (Up, Down, Right, Left, Stay), 2 units per step.
Walls: shelves in rows and aisles plus the boundary (``rtmr.envs.warehouse.layout``).
Obstacles: K agent-sized robots driving continuously between stations along the aisle lanes,
1 unit per step, never through shelves (``rtmr.envs.warehouse.robots``).
Goal: moves in random bursts of 10-20 steps (Table 4).
Reward, termination, truncation and planner: ``rtmr.envs.gridworld.env``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.interface import MOVES
from rtmr.envs.gridworld import geometry
from rtmr.envs.gridworld.env import GridWorld, pick_clear, shared_params
from rtmr.envs.gridworld.motion import int_from_bits
from rtmr.envs.gridworld.types import GridWorldParams, GridWorldState
from rtmr.envs.warehouse import layout as floor_lib
from rtmr.envs.warehouse.robots import Robots, robots_step

WarehouseParams = GridWorldParams
WarehouseState = GridWorldState


class Warehouse(GridWorld):
    """The Warehouse environment; see the module docstring."""

    obstacle_kind = "box"
    obstacle_size = float(floor_lib.ROBOT_HALF)

    def __init__(
        self,
        layout: tuple[str, ...] | None = None,
        stations: tuple[tuple[int, int], ...] | None = None,
        num_obstacles: int = 20,
        view_size: int = 32,
        plan_capacity: int = 256,
        plan_resolution: int = 2,
        start_candidates: int = 64,
    ):
        """
        Args:
            layout: walls as text rows, one character per 2 × 2-unit cell, ``'#'`` a wall; None is
                the paper-sized warehouse with robot lanes (``layout.default_floor``).
            stations: robot destinations, (x, y) world units, for a custom ``layout`` (None: the
                free robot centres on an 8-unit lattice). Ignored by the default floor.
            num_obstacles: K robots.
            view_size: N, observation side in pixels (2 units each).
            plan_capacity: most waypoints a plan holds.
            plan_resolution: planner lattice spacing in units (2 or 4).
            start_candidates: candidate positions drawn per start position at reset.
        """
        if layout is None:
            floor = floor_lib.default_floor()
        else:
            floor = floor_lib.custom_floor(geometry.parse_layout(layout), stations)
        floor_lib.check_floor(floor, num_obstacles)
        super().__init__(floor.walls, num_obstacles, view_size, plan_capacity, plan_resolution, start_candidates)
        self.floor = floor
        index, bits = floor_lib.route_moves(floor.roads, floor.stations, np.asarray(MOVES))
        self.stations = jnp.asarray(floor.stations)  # [D, 2] int32
        self.road_index = jnp.asarray(index)  # [H + 1, W + 1] int32
        self.route_bits = jnp.asarray(bits)  # [D, R] uint8
        ys, xs = np.nonzero(floor.roads)
        self.road_cells = jnp.asarray(np.stack([xs, ys], -1).astype(np.int32))  # [R, 2] robot starts

    def default_params(
        self,
        horizon: int = 500,
        goal_move_prob: float = 0.25,
        goal_move_min: int = 10,
        goal_move_max: int = 20,
        success_reward: float = 1.0,
        collision_reward: float = -1.0,
        progress_weight: float = 4.0,
        start_distance: float = 48.0,
        obstacle_clearance: float = 16.0,
        plan_margin: int = 2,
    ) -> WarehouseParams:
        """Validated params; the defaults are the paper's (Table 4) where it gives them."""
        return WarehouseParams(
            **shared_params(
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
        )

    def init_obstacles(self, key: jax.Array, agent: jax.Array, params: WarehouseParams) -> Robots:
        """Robots on the lanes, each the first of ``start_candidates`` draws clear of the agent,
        with random destinations and headings."""
        k, m = self.num_obstacles, self.start_candidates
        bits = jax.random.bits(key, (k, m + 2), jnp.uint32)
        draws = int_from_bits(bits[:, :m], 0, self.road_cells.shape[0] - 1)
        positions = pick_clear(self.road_cells[draws], agent, params.obstacle_clearance).reshape(k, 2)
        return Robots(
            position=positions,
            destination=int_from_bits(bits[:, m], 0, self.stations.shape[0] - 1),
            direction=int_from_bits(bits[:, m + 1], 0, 3),
        )

    def move_obstacles(self, key: jax.Array, obstacles: Robots, params: WarehouseParams) -> Robots:
        del params
        return robots_step(key, obstacles, self.stations, self.road_index, self.route_bits)
