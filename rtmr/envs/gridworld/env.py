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

Checking positions after the step cannot miss a contact (why: ``docs/environments.md``).

Reward R_e: ``success_reward`` on success, ``collision_reward`` on collision, plus the progress
term ``progress_weight · (|agent − goal'| − |agent' − goal'|) / world_size``: how much closer the
agent's own move brought it to the goal's new position (primes: after the step). It is zero for
Stay and for a blocked move, and it does not reward surviving or ending an episode (why not a
potential-based term: ``docs/environments.md``). With ``collision_refund = c`` a collision also
takes back ``c`` times the episode's net progress reward so far, when positive. The plan cost r^p
is the real-time wrapper's, not the environment's.

Start states: ``rtmr.envs.gridworld.generator``. Planner f: ``rtmr.envs.gridworld.lattice``.
Tunable settings, their defaults and validation: ``rtmr.envs.gridworld.types.GridWorldConfig``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core import raster
from rtmr.core.interface import MOVES, NUM_CONTROLS, STAY, ObservationSpec, Transition
from rtmr.core import validation
from rtmr.core.validation import require
from rtmr.core.planner import PLAN_VIEWS, Plan, check_capacity, empty_plan, plan_ahead
from rtmr.core.realtime import PlanningEnvironment
from rtmr.envs import episode
from rtmr.envs.gridworld import generator, geometry, motion, observation
from rtmr.envs.gridworld.geometry import AGENT_HALF, AGENT_SPEED, CELL, GOAL_HALF
from rtmr.envs.gridworld.lattice import Lattice
from rtmr.envs.gridworld.types import GridWorldConfig, GridWorldParams, GridWorldState


class GridWorld(PlanningEnvironment):
    """Base class of the two gridworlds; subclasses add their layout and their obstacles.

    Observation: [N, N, 5] uint8 egocentric image, channels (obstacles, previous obstacles, goal,
    walls, plan); see ``rtmr.envs.gridworld.observation``. Action: the five controls (Up, Down,
    Right, Left, Stay). Reward, termination and truncation: see the module docstring.

    Subclasses set ``obstacle_kind`` (``"box"``: squares of half side ``obstacle_size``;
    ``"disk"``: disks of radius ``obstacle_size``) and ``config_class`` (their tunable settings),
    and implement ``init_obstacles`` and ``move_obstacles``.
    """

    num_actions = NUM_CONTROLS
    stay_action = STAY
    obstacle_kind: str = "box"
    obstacle_size: float = 2.0
    #: the tunable settings: ``default_params(**settings)`` is ``config_class(**settings).params()``
    config_class: ClassVar[type[GridWorldConfig]] = GridWorldConfig

    def __init__(
        self,
        walls: np.ndarray,
        num_obstacles: int,
        view_size: int,
        plan_capacity: int,
        plan_resolution: int,
        start_candidates: int,
        plan_view: str = "line",
    ):
        """
        Args:
            walls: [H_cells, W_cells] bool wall grid, ``CELL`` units per cell.
            num_obstacles: K moving obstacles (static).
            view_size: N, observation side in pixels of ``CELL`` units; even (static).
            plan_capacity: most waypoints a plan holds (static).
            plan_resolution: planner lattice spacing in units, 2 or 4 (static).
            start_candidates: candidates drawn per start position at reset (static).
            plan_view: how the plan channel draws p (static): ``"line"``, the whole path, as the
                paper's "renders the plan by interpolating the waypoints"; ``"ahead"``, only the
                part from the waypoint nearest the agent to the end, so the line's direction shows
                (``docs/environments.md``).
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
        require(plan_view in PLAN_VIEWS, "plan_view", plan_view, f"one of {', '.join(PLAN_VIEWS)}")
        self.plan_view = plan_view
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
        self.lattice = Lattice(agent_free, self.height, self.width, plan_resolution, plan_capacity,
                               self.obstacle_kind, self.obstacle_size)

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

    # --- the Environment contract ------------------------------------------------------------

    def default_params(self, **settings: Any) -> GridWorldParams:
        """Validated traced params: ``config_class(**settings).params()`` (see ``types``)."""
        return self.config_class(**settings).params()

    def init(self, key: jax.Array, params: GridWorldParams) -> GridWorldState:
        """A start state (``generator.start_state``): agent and goal in free space at least
        ``start_distance`` apart (when one of ``start_candidates`` goal draws allows it, else the
        farthest draw), obstacles clear of the agent."""
        return generator.start_state(key, self.start_cells, self.start_candidates, params, self.init_obstacles)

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

        progress = self.progress(state.agent, agent, goal.position, params)
        reward, counters = episode.step_counters(state, t, success, collision, truncated, progress, params)
        new = GridWorldState(agent=agent, goal=goal, obstacles=obstacles, previous_obstacles=state.obstacles.position,
                             **counters)
        return Transition(state=new, reward=reward, terminated=terminated, truncated=truncated)

    def progress(self, agent: jax.Array, agent_next: jax.Array, goal: jax.Array, params: GridWorldParams) -> jax.Array:
        """``progress_weight · (|agent − goal| − |agent_next − goal|) / world_size``, [] float32:
        the agent's approach to ``goal`` (its position after the step) by its own move."""
        before = jnp.linalg.norm((agent - goal).astype(jnp.float32))
        after = jnp.linalg.norm((agent_next - goal).astype(jnp.float32))
        return params.progress_weight * (before - after) / self.world_size

    def metrics(self, state: GridWorldState) -> dict[str, jax.Array]:
        return episode.metrics(state)

    # --- planner and observation -------------------------------------------------------------

    def empty_plan(self) -> Plan:
        return empty_plan(self.plan_capacity)

    def plan_grid(self, state: GridWorldState, params: GridWorldParams) -> tuple[jax.Array, jax.Array, jax.Array]:
        """The planner's search problem for ``state``: free [Hn, Wn] bool nodes, start [2] int32
        node and goal [2] int32 node (forced free); see ``lattice.Lattice.grid``."""
        return self.lattice.grid(state.agent, state.goal.position, state.obstacles.position, params.plan_margin)

    def plan(self, state: GridWorldState, params: GridWorldParams) -> Plan:
        """f(s): the shortest agent path to the goal avoiding walls and the obstacles as they are in
        ``state`` (grown by ``plan_margin``); waypoints are agent centres in world units."""
        return self.lattice.plan(state.agent, state.goal.position, state.obstacles.position, params.plan_margin)

    def view_origin(self, agent: jax.Array) -> jax.Array:
        """[2] int32 world (x, y) of the top-left corner of the agent's view."""
        return agent - (self.view_size // 2) * CELL

    def observation_spec(self) -> ObservationSpec:
        """[N, N, 5] uint8, channels ``observation.CHANNELS``."""
        return ObservationSpec(image=(self.view_size, self.view_size, len(observation.CHANNELS)),
                               channels=observation.CHANNELS)

    def avoid_action(self, state: GridWorldState, image: jax.Array) -> jax.Array:
        """Avoid Obstacles While Waiting's control: directly away from the nearest obstacle pixel in
        view (``observation.avoid_control``)."""
        del state
        return observation.avoid_control(image)

    def draw(self, state: GridWorldState, plan: Plan, params: GridWorldParams) -> jax.Array:
        """The observation with ``plan`` drawn in: [N, N, 5] uint8 (see ``observation``)."""
        del params
        n = self.view_size
        origin = self.view_origin(state.agent)
        both = jnp.stack([state.obstacles.position, state.previous_obstacles])  # [2, K, 2]
        obstacles = self.draw_obstacles(both, origin)  # [2, N, N]
        goal = observation.box_coverage(state.goal.position[None, :], GOAL_HALF, origin, n)
        if self.plan_view == "ahead":
            plan = plan_ahead(plan, state.agent)
        if self.plan_resolution == CELL:  # waypoints are adjacent pixels
            line = observation.waypoint_pixels(plan.waypoints, plan.count, origin, n)
        else:
            samples = self.plan_resolution // CELL
            line = raster.polyline(plan.waypoints, plan.count, origin.astype(jnp.float32), CELL, n, samples)
        walls = observation.wall_crop(self.padded_walls, origin, n).astype(jnp.float32) / 255.0
        # One stack and one quantisation of all five channels: measurably cheaper under vmap
        # than interleaving the (already uint8) wall crop into a uint8 stack.
        return raster.to_uint8(jnp.stack([obstacles[0], obstacles[1], goal, walls, line], axis=-1))

