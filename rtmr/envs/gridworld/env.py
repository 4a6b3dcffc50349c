"""``GridWorld``: what Warehouse and Evade share (paper, Sections 5 and 6.1, Table 4).

One step, from t to t + 1, in this order:

1. the agent moves 2 units by its control action, unless its square would then overlap a wall or
   leave the world, in which case it stays where it is;
2. the goal moves (random bursts, ``rtmr.envs.gridworld.motion``) and the obstacles move (the
   environment's own rule); neither ever enters a wall;
3. the new positions are compared: the agent's square overlapping any obstacle is a *collision*,
   overlapping the goal's square is *reaching* it. Either terminates the episode. A step that does
   both counts as a collision and not a success (the paper's success is "reached without
   collision"). Otherwise the episode is truncated when ``t + 1 == horizon``: a time-out.

Relative speeds are at most 3 units per step and every overlap spans at least 8 units, so checking
the positions after the step cannot miss a contact that happened during it.

Reward R_e: ``success_reward`` on success, ``collision_reward`` on collision, plus the progress
term ``progress_weight · (|agent − goal'| − |agent' − goal'|) / world_size``: how much closer the
agent's own move brought it to the goal's new position (primes: after the step). It is zero for
Stay and for a blocked move, and it does not reward surviving or ending an episode (why not a
potential-based term: ``docs/environments.md``). The plan cost r^p is the real-time wrapper's,
not the environment's.

The planner f (``plan``) runs a breadth-first search over the agent's configuration space: nodes
are agent centres on a ``plan_resolution``-unit lattice, one node per agent move at the default
resolution of 2. A node is free when the agent's square there overlaps no wall (a table built at
construction) and no obstacle, where it was at request time, grown by ``plan_margin`` units.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core import raster
from rtmr.core.interface import MOVES, NUM_CONTROLS, Transition
from rtmr.core import validation
from rtmr.core.validation import require
from rtmr.core.planner import Plan, check_capacity, empty_plan, grid_shortest_path
from rtmr.core.realtime import PlanningEnvironment
from rtmr.envs.gridworld import geometry, motion, observation
from rtmr.envs.gridworld.geometry import AGENT_HALF, AGENT_SPEED, CELL, GOAL_HALF
from rtmr.envs.gridworld.types import GridWorldParams, GridWorldState


class GridWorld(PlanningEnvironment):
    """Base class of the two gridworlds; subclasses add their layout and their obstacles.

    Observation: [N, N, 5] uint8 egocentric image, channels (obstacles, previous obstacles, goal,
    walls, plan); see ``rtmr.envs.gridworld.observation``. Action: the five controls (Up, Down,
    Right, Left, Stay). Reward, termination and truncation: see the module docstring.

    Subclasses set ``obstacle_kind`` (``"box"``: squares of half side ``obstacle_size``;
    ``"disk"``: disks of radius ``obstacle_size``) and implement ``init_obstacles`` and
    ``move_obstacles``.
    """

    num_actions = NUM_CONTROLS
    obstacle_kind: str = "box"
    obstacle_size: float = 2.0

    def __init__(
        self,
        walls: np.ndarray,
        num_obstacles: int,
        view_size: int,
        plan_capacity: int,
        plan_resolution: int,
        start_candidates: int,
    ):
        """
        Args:
            walls: [H_cells, W_cells] bool wall grid, ``CELL`` units per cell.
            num_obstacles: K moving obstacles (static).
            view_size: N, observation side in pixels of ``CELL`` units; even (static).
            plan_capacity: most waypoints a plan holds (static).
            plan_resolution: planner lattice spacing in units, 2 or 4 (static).
            start_candidates: candidates drawn per start position at reset (static).
        """
        validation.check_int("num_obstacles", num_obstacles, 0)
        require(validation.is_int(view_size) and view_size >= 4 and view_size % 2 == 0, "view_size", view_size,
                "an even integer >= 4 (pixels)")
        check_capacity(plan_capacity)
        require(plan_resolution in (2, 4), "plan_resolution", plan_resolution, "2 or 4 (units per planner node)")
        require(validation.is_int(start_candidates) and start_candidates >= 1, "start_candidates", start_candidates,
                "an integer >= 1")
        self.walls = np.asarray(walls, bool)  # [H_cells, W_cells]
        self.num_obstacles = num_obstacles
        self.view_size = view_size
        self.plan_capacity = plan_capacity
        self.plan_resolution = plan_resolution
        self.start_candidates = start_candidates
        self.height = CELL * self.walls.shape[0]  # world units
        self.width = CELL * self.walls.shape[1]
        self.world_size = max(self.height, self.width)

        units = geometry.unit_walls(self.walls)
        agent_free = geometry.footprint_free(units, geometry.box_footprint(AGENT_HALF))
        self.agent_free_np = agent_free  # [H + 1, W + 1] bool, also the goal's (same size)
        self.agent_free = jnp.asarray(agent_free)
        starts = geometry.positions(agent_free, step=AGENT_SPEED)
        require(len(starts) >= 1, "layout", geometry.layout_text(self.walls), "room for the agent's 4 × 4 square")
        self.start_cells = jnp.asarray(starts)  # [F, 2] int32 agent and goal starts
        padded = np.pad(self.walls, view_size, constant_values=True).astype(np.uint8) * 255
        self.padded_walls = jnp.asarray(padded)  # [H_cells + 2N, W_cells + 2N] uint8

        if self.obstacle_kind == "disk":
            self.disk_stamp = observation.disk_stamp(self.obstacle_size)  # separable pixel coverage
        r = plan_resolution
        self.plan_free_np = agent_free[: self.height : r, : self.width : r].copy()  # [Hn, Wn] nodes at r * (i, j)
        self.plan_free = jnp.asarray(self.plan_free_np)
        self.node_x = jnp.arange(self.plan_free_np.shape[1], dtype=jnp.int32) * r  # [Wn] node centres
        self.node_y = jnp.arange(self.plan_free_np.shape[0], dtype=jnp.int32) * r  # [Hn]

    # --- hooks -------------------------------------------------------------------------------

    def init_obstacles(self, key: jax.Array, agent: jax.Array, params: Any) -> Any:
        """A fresh obstacle state clear of the agent at ``agent`` ([2] int32)."""
        raise NotImplementedError

    def move_obstacles(self, key: jax.Array, obstacles: Any, params: Any) -> Any:
        """The obstacle state one step later."""
        raise NotImplementedError

    # --- shapes ------------------------------------------------------------------------------

    def hits(self, agent: jax.Array, obstacles: jax.Array, margin: jax.Array | float = 0) -> jax.Array:
        """[K] bool, the agent's square at ``agent`` overlaps each obstacle grown by ``margin``."""
        if self.obstacle_kind == "box":
            return geometry.boxes_overlap(agent[None, :], obstacles, AGENT_HALF + self.obstacle_size + margin)
        return geometry.box_disk_overlap(agent[None, :], AGENT_HALF, obstacles, self.obstacle_size + margin)

    def draw_obstacles(self, positions: jax.Array, origin: jax.Array) -> jax.Array:
        """[..., K, 2] int32 centres -> [..., N, N] float32 coverage in the view at ``origin``."""
        if self.obstacle_kind == "box":
            return observation.box_coverage(positions, self.obstacle_size, origin, self.view_size)
        return observation.stamp_coverage(positions, self.disk_stamp, origin, self.view_size)

    def blocked_nodes(self, obstacles: jax.Array, margin: jax.Array) -> jax.Array:
        """[Hn, Wn] bool planner nodes where the agent would overlap an obstacle grown by ``margin``."""
        dx = jnp.abs(self.node_x[None, :] - obstacles[:, 0:1]).astype(jnp.float32)  # [K, Wn]
        dy = jnp.abs(self.node_y[None, :] - obstacles[:, 1:2]).astype(jnp.float32)  # [K, Hn]
        margin = jnp.asarray(margin, jnp.float32)
        if self.obstacle_kind == "box":
            reach = AGENT_HALF + self.obstacle_size + margin
            near_x = (dx < reach).astype(jnp.float32)
            near_y = (dy < reach).astype(jnp.float32)
            return jnp.einsum("kr,kc->rc", near_y, near_x) > 0.5
        gx = jnp.maximum(dx - AGENT_HALF, 0.0) ** 2
        gy = jnp.maximum(dy - AGENT_HALF, 0.0) ** 2
        inside = gy[:, :, None] + gx[:, None, :] < (self.obstacle_size + margin) ** 2
        return jnp.any(inside, axis=0)

    # --- the Environment contract ------------------------------------------------------------

    def init(self, key: jax.Array, params: GridWorldParams) -> GridWorldState:
        """A start state: agent and goal in free space at least ``start_distance`` apart (when one
        of ``start_candidates`` goal draws allows it, else the farthest draw), obstacles clear of
        the agent."""
        key_starts, key_obstacles = jax.random.split(key)
        n_starts = self.start_cells.shape[0]
        m = self.start_candidates
        bits = jax.random.bits(key_starts, (m + 2,), jnp.uint32)
        agent = self.start_cells[motion.int_from_bits(bits[0], 0, n_starts - 1)]
        candidates = self.start_cells[motion.int_from_bits(bits[1 : m + 1], 0, n_starts - 1)]
        goal = pick_far(candidates, agent, params.start_distance)
        obstacles = self.init_obstacles(key_obstacles, agent, params)
        false = jnp.zeros((), bool)
        return GridWorldState(
            agent=agent,
            goal=motion.idle(goal, bits[m + 1]),
            obstacles=obstacles,
            previous_obstacles=obstacles.position,
            t=jnp.zeros((), jnp.int32),
            success=false,
            collision=false,
            timeout=false,
            episode_return=jnp.zeros((), jnp.float32),
        )

    def transition(self, key: jax.Array, state: GridWorldState, action: jax.Array, params: GridWorldParams) -> Transition:
        key_goal, key_obstacles = jax.random.split(key)
        target = state.agent + AGENT_SPEED * MOVES[action]
        agent = jnp.where(geometry.free_at(self.agent_free, target), target, state.agent)
        goal = motion.burst_step(
            key_goal, state.goal, self.agent_free, params.goal_move_prob, params.goal_move_min, params.goal_move_max
        )
        obstacles = self.move_obstacles(key_obstacles, state.obstacles, params)

        collision = jnp.any(self.hits(agent, obstacles.position))
        reached = geometry.boxes_overlap(agent, goal.position, AGENT_HALF + GOAL_HALF)
        success = reached & ~collision
        terminated = collision | reached
        t = state.t + 1
        truncated = ~terminated & (t >= params.horizon)

        reward = (
            jnp.where(success, params.success_reward, 0.0)
            + jnp.where(collision, params.collision_reward, 0.0)
            + self.progress(state.agent, agent, goal.position, params)
        ).astype(jnp.float32)
        new = GridWorldState(
            agent=agent,
            goal=goal,
            obstacles=obstacles,
            previous_obstacles=state.obstacles.position,
            t=t,
            success=success,
            collision=collision,
            timeout=truncated,
            episode_return=state.episode_return + reward,
        )
        return Transition(state=new, reward=reward, terminated=terminated, truncated=truncated)

    def progress(self, agent: jax.Array, agent_next: jax.Array, goal: jax.Array, params: GridWorldParams) -> jax.Array:
        """``progress_weight · (|agent − goal| − |agent_next − goal|) / world_size``, [] float32:
        the agent's approach to ``goal`` (its position after the step) by its own move."""
        before = jnp.linalg.norm((agent - goal).astype(jnp.float32))
        after = jnp.linalg.norm((agent_next - goal).astype(jnp.float32))
        return params.progress_weight * (before - after) / self.world_size

    def metrics(self, state: GridWorldState) -> dict[str, jax.Array]:
        return {
            "success": state.success.astype(jnp.float32),
            "collision": state.collision.astype(jnp.float32),
            "timeout": state.timeout.astype(jnp.float32),
            "length": state.t.astype(jnp.float32),
            "return": state.episode_return,
        }

    # --- planner and observation -------------------------------------------------------------

    def empty_plan(self) -> Plan:
        return empty_plan(self.plan_capacity)

    def plan_grid(self, state: GridWorldState, params: GridWorldParams) -> tuple[jax.Array, jax.Array, jax.Array]:
        """The planner's search problem for ``state``.

        Returns:
            free [Hn, Wn] bool nodes, start [2] int32 node and goal [2] int32 node (forced free).
        """
        start = self.nearest_node(state.agent)
        goal = self.nearest_node(state.goal.position)
        free = self.plan_free & ~self.blocked_nodes(state.obstacles.position, params.plan_margin)
        return free.at[goal[1], goal[0]].set(True), start, goal

    def nearest_node(self, position: jax.Array) -> jax.Array:
        """The planner node nearest ``position`` whose agent square is clear of walls, [2] int32.

        Among the up to four lattice nodes around ``position`` (all within ``plan_resolution - 1``
        units on each axis, so the agent there overlaps a 4 × 4 square at ``position``) it prefers
        a wall-free one; the goal's square is wall-free, so at resolution 2 one always is.
        """
        r = self.plan_resolution
        lo = position // r
        hi = (position + r - 1) // r
        corners = jnp.stack([lo, jnp.stack([hi[0], lo[1]]), jnp.stack([lo[0], hi[1]]), hi])  # [4, 2]
        hn, wn = self.plan_free_np.shape
        corners = jnp.clip(corners, 0, jnp.array([wn - 1, hn - 1]))
        clear = self.plan_free[corners[:, 1], corners[:, 0]]
        d2 = jnp.sum((corners * r - position) ** 2, axis=-1)
        return corners[jnp.argmin(jnp.where(clear, d2, d2 + 4 * r * r))]

    def plan(self, state: GridWorldState, params: GridWorldParams) -> Plan:
        """f(s): the shortest agent path to the goal avoiding walls and the obstacles as they are in
        ``state`` (grown by ``plan_margin``); waypoints are agent centres in world units."""
        free, start, goal = self.plan_grid(state, params)
        path = grid_shortest_path(free, start, goal, self.plan_capacity)
        waypoints = (path.cells * self.plan_resolution).astype(jnp.float32)
        return Plan(waypoints=waypoints, count=path.count, partial=~path.reached)

    def view_origin(self, agent: jax.Array) -> jax.Array:
        """[2] int32 world (x, y) of the top-left corner of the agent's view."""
        return agent - (self.view_size // 2) * CELL

    def draw(self, state: GridWorldState, plan: Plan, params: GridWorldParams) -> jax.Array:
        """The observation with ``plan`` drawn in: [N, N, 5] uint8 (see ``observation``)."""
        del params
        n = self.view_size
        origin = self.view_origin(state.agent)
        both = jnp.stack([state.obstacles.position, state.previous_obstacles])  # [2, K, 2]
        obstacles = self.draw_obstacles(both, origin)  # [2, N, N]
        goal = observation.box_coverage(state.goal.position[None, :], GOAL_HALF, origin, n)
        if self.plan_resolution == CELL:  # waypoints are adjacent pixels
            line = observation.waypoint_pixels(plan.waypoints, plan.count, origin, n)
        else:
            samples = self.plan_resolution // CELL
            line = raster.polyline(plan.waypoints, plan.count, origin.astype(jnp.float32), CELL, n, samples)
        walls = observation.wall_crop(self.padded_walls, origin, n).astype(jnp.float32) / 255.0
        # One stack and one quantisation of all five channels: measurably cheaper under vmap
        # than interleaving the (already uint8) wall crop into a uint8 stack.
        return raster.to_uint8(jnp.stack([obstacles[0], obstacles[1], goal, walls, line], axis=-1))


def pick_far(candidates: jax.Array, anchor: jax.Array, distance: jax.Array) -> jax.Array:
    """The first of ``candidates`` ([M, 2]) at least ``distance`` from ``anchor``, else the farthest."""
    d = jnp.linalg.norm((candidates - anchor).astype(jnp.float32), axis=-1)
    ok = d >= distance
    return candidates[jnp.where(jnp.any(ok), jnp.argmax(ok), jnp.argmax(d))]


def pick_clear(candidates: jax.Array, anchor: jax.Array, distance: jax.Array) -> jax.Array:
    """Per row of ``candidates`` ([K, M, 2]): the first at least ``distance`` from ``anchor``, else
    the farthest. Returns [K, 2]."""
    return jax.vmap(pick_far, in_axes=(0, None, None))(candidates, anchor, distance)


def check_int(field: str, value: Any, low: int, high: int | None = None) -> jax.Array:
    """Validate an integer setting in ``[low, high]``; returns it as a [] int32 array."""
    return jnp.int32(validation.check_int(field, value, low, high))


def check_float(field: str, value: Any, low: float, high: float) -> jax.Array:
    """Validate a number in ``[low, high]``; [] float32."""
    low_ = None if low == float("-inf") else low
    high_ = None if high == float("inf") else high
    return jnp.float32(validation.check_number(field, value, low_, high_))


def shared_params(
    *,
    horizon: int,
    goal_move_prob: float,
    goal_move_min: int,
    goal_move_max: int,
    success_reward: float,
    collision_reward: float,
    progress_weight: float,
    start_distance: float,
    obstacle_clearance: float,
    plan_margin: int,
) -> dict[str, jax.Array]:
    """Validated fields of ``GridWorldParams`` (each refused with a message naming it)."""
    inf = float("inf")
    values = dict(
        horizon=check_int("horizon", horizon, 1),
        goal_move_prob=check_float("goal_move_prob", goal_move_prob, 0.0, 1.0),
        goal_move_min=check_int("goal_move_min", goal_move_min, 1),
        goal_move_max=check_int("goal_move_max", goal_move_max, 1),
        success_reward=check_float("success_reward", success_reward, -inf, inf),
        collision_reward=check_float("collision_reward", collision_reward, -inf, 0.0),
        progress_weight=check_float("progress_weight", progress_weight, 0.0, inf),
        start_distance=check_float("start_distance", start_distance, 0.0, inf),
        obstacle_clearance=check_float("obstacle_clearance", obstacle_clearance, 0.0, inf),
        plan_margin=check_int("plan_margin", plan_margin, 0),
    )
    require(goal_move_max >= goal_move_min, "goal_move_max", goal_move_max, f"an integer >= goal_move_min ({goal_move_min})")
    return values
