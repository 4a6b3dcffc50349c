"""Warehouse (paper, Section 6.1): a warehouse floor shared with 20 robots doing their own tasks.

Observation: [N, N, 5] uint8 egocentric image (obstacles, previous obstacles, goal, walls, plan).
Action: the five controls (Up, Down, Right, Left, Stay), 2 units per step.
Walls: shelves in rows and aisles plus the boundary (``rtmr.envs.warehouse.layout``; ``aisle_width``).
Obstacles: K agent-sized robots driving continuously between stations, 1 unit per step, never
through shelves (``rtmr.envs.warehouse.robots``): along the aisles' centre lanes (``robot_routes=
"lanes"``, the default) or anywhere on the floor (``"floor"``).
Goal: moves in random bursts of 10-20 steps (Table 4).
Reward, termination and truncation: ``rtmr.envs.gridworld.env``; planner: ``rtmr.envs.gridworld.lattice``;
start states: ``rtmr.envs.gridworld.generator`` and this package's ``generator``; settings: ``WarehouseConfig``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.interface import MOVES
from rtmr.core.validation import require
from rtmr.envs.gridworld import geometry
from rtmr.envs.gridworld.env import GridWorld
from rtmr.envs.gridworld.types import GridWorldConfig, GridWorldParams, GridWorldState
from rtmr.envs.warehouse import layout as floor_lib
from rtmr.envs.warehouse.generator import robot_starts
from rtmr.envs.warehouse.robots import Robots, robots_step

#: Where the default floor's robots drive (``Warehouse(robot_routes=...)``).
ROBOT_ROUTES = ("lanes", "floor")

WarehouseParams = GridWorldParams
WarehouseState = GridWorldState


@dataclasses.dataclass(frozen=True)
class WarehouseConfig(GridWorldConfig):
    """Warehouse's tunable settings: ``GridWorldConfig`` as it stands (its goal bursts of 10-20
    steps are Warehouse's, Table 4)."""


class Warehouse(GridWorld):
    """The Warehouse environment; see the module docstring."""

    obstacle_kind = "box"
    obstacle_size = float(floor_lib.ROBOT_HALF)
    config_class = WarehouseConfig

    def __init__(
        self,
        layout: tuple[str, ...] | None = None,
        stations: tuple[tuple[int, int], ...] | None = None,
        num_obstacles: int = 20,
        view_size: int = 32,
        plan_capacity: int = 256,
        plan_resolution: int = 2,
        start_candidates: int = 64,
        plan_view: str = "line",
        robot_routes: str = "lanes",
        aisle_width: int = floor_lib.AISLE_WIDTH,
    ):
        """
        Args:
            layout: walls as text rows, one character per 2 × 2-unit cell, ``'#'`` a wall; None is
                the paper-sized warehouse with robot lanes (``layout.default_floor``).
            stations: robot destinations, (x, y) world units, for a custom ``layout`` (None: the
                free robot centres on an 8-unit lattice). Ignored by the default floor.
            num_obstacles: K robots.
            view_size, plan_capacity, plan_resolution, start_candidates, plan_view: see ``GridWorld``.
            robot_routes: where the default floor's robots drive: ``"lanes"``, the aisles' centre
                lines (62 stations on them), or ``"floor"``, shortest routes between stations all
                over the floor (``layout.open_floor``). A custom ``layout``'s robots always drive
                wherever they fit.
            aisle_width: the default floor's vertical aisles in units (cross aisles 2 wider), even,
                8-16; narrower aisles mean wider shelves and the same robots on less floor
                (``layout.shelf_measures``). Only for the default floor.
        """
        require(robot_routes in ROBOT_ROUTES, "robot_routes", robot_routes, f"one of {', '.join(ROBOT_ROUTES)}")
        self.robot_routes = robot_routes
        self.aisle_width = aisle_width
        if layout is None:
            build = floor_lib.default_floor if robot_routes == "lanes" else floor_lib.open_floor
            floor = build(aisle_width)
        else:
            require(aisle_width == floor_lib.AISLE_WIDTH, "aisle_width", aisle_width,
                    f"{floor_lib.AISLE_WIDTH} (the default) with a custom layout, whose walls are its own")
            floor = floor_lib.custom_floor(geometry.parse_layout(layout), stations)
        floor_lib.check_floor(floor, num_obstacles)
        super().__init__(floor.walls, num_obstacles, view_size, plan_capacity, plan_resolution, start_candidates, plan_view)
        self.floor = floor
        index, bits = floor_lib.route_moves(floor.roads, floor.stations, np.asarray(MOVES))
        self.stations = jnp.asarray(floor.stations)  # [D, 2] int32
        self.road_index = jnp.asarray(index)  # [H + 1, W + 1] int32
        self.route_bits = jnp.asarray(bits)  # [D, R] uint8
        ys, xs = np.nonzero(floor.roads)
        self.road_cells = jnp.asarray(np.stack([xs, ys], -1).astype(np.int32))  # [R, 2] robot starts

    def init_obstacles(self, key: jax.Array, agent: jax.Array, params: WarehouseParams) -> Robots:
        """Robots on the lanes, each the first of ``start_candidates`` draws clear of the agent,
        with random destinations and headings."""
        return robot_starts(key, agent, self.road_cells, self.stations.shape[0], self.num_obstacles,
                            self.start_candidates, params.obstacle_clearance)

    def move_obstacles(self, key: jax.Array, obstacles: Robots, params: WarehouseParams) -> Robots:
        del params
        return robots_step(key, obstacles, self.stations, self.road_index, self.route_bits)
