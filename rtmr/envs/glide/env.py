"""Glide: a point mass with inertia among drifting disks, at the scale of the paper's gridworlds.

A continuous 2-D world of Table 4's scale: 160 × 160 units, a border wall 2 units thick, the
agent a disk of radius 2 whose controls are accelerations, a goal of radius 2 drifting in bursts,
and K disks of radius 6 drifting in bursts (``rtmr.envs.glide.dynamics``).

One step, from t to t + 1, in this order:

1. the agent's velocity changes by its control (Up, Down, Right, Left: ``acceleration`` along
   the axis; Stay: brake by up to ``acceleration``), is clipped to ``max_speed``, and the agent
   moves by it;
2. the goal and the disks drift (bursts, any heading; neither ever enters a wall);
3. contact over the step: the agent coming within ``agent_radius + obstacle_radius`` of a disk at
   any moment of the step (``dynamics.closest_approach``), or its disk overlapping a wall, is a
   *collision*; coming within ``agent_radius + goal_radius`` of the goal is *reaching* it. Either
   terminates the episode; a step with both is a collision and not a success (the gridworlds'
   rule). Otherwise the episode is truncated when ``t + 1 == horizon``: a time-out.

Reward R_e: the gridworlds' (``rtmr.envs.gridworld.env``): ``success_reward``,
``collision_reward``, the progress term ``progress_weight · (|agent − goal'| − |agent' − goal'|) /
160`` and the collision refund. The plan cost r^p is the real-time wrapper's.

Start states: ``generator``; planner f: ``planners`` (MPPI); observation: ``observation``;
settings: ``types.GlideConfig``. The reasons for the choices: ``docs/environments.md``, "Glide".
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax
import jax.numpy as jnp

from rtmr.core.interface import DOWN, LEFT, NUM_CONTROLS, RIGHT, STAY, UP, ImageAndVector, ObservationSpec, Transition
from rtmr.core.planner import PLAN_VIEWS, Plan, check_capacity, empty_plan, plan_ahead
from rtmr.core.realtime import PlanningEnvironment
from rtmr.core.validation import check_int, is_int, require
from rtmr.envs import episode
from rtmr.envs.glide import dynamics, generator, observation
from rtmr.envs.glide.planners import MPPI
from rtmr.envs.glide.types import Arena, GlideConfig, GlideParams, GlideState


class Glide(PlanningEnvironment):
    """The Glide environment (module docstring).

    Observation: ``ImageAndVector``: image [N, N, 5] uint8 egocentric (obstacles, previous
    obstacles, goal, walls, plan; 2 units per pixel), vector [2] float32 the agent's velocity /
    ``max_speed``. Action: the five controls as accelerations (Up, Down, Right, Left; Stay
    brakes). Reward, termination and truncation: the module docstring. Metrics: ``success``,
    ``collision``, ``timeout``, ``length``, ``return`` (the gridworlds' names).
    """

    num_actions = NUM_CONTROLS
    #: Stay brakes: held while waiting (Freeze), it brings the agent to rest within
    #: ``max_speed / acceleration`` steps and keeps it there
    stay_action = STAY
    config_class: ClassVar[type[GlideConfig]] = GlideConfig

    def __init__(
        self,
        num_obstacles: int = 16,
        view_size: int = 32,
        plan_capacity: int = 256,
        plan_view: str = "ahead",
        start_candidates: int = 64,
        plan_samples: int = 256,
        plan_horizon: int = 20,
        plan_iterations: int = 3,
    ):
        """
        Args:
            num_obstacles: K drifting disks (static).
            view_size: N, the observation's side in pixels of 2 units; even (static).
            plan_capacity: most waypoints a plan holds (static; >= plan_horizon + 1).
            plan_view: how the plan channel draws p (static): ``"line"``, the whole plan;
                ``"ahead"``, the part from the waypoint nearest the agent on (the gridworlds' v1+).
            start_candidates: draws per goal and per disk at reset (static).
            plan_samples, plan_horizon, plan_iterations: S, H and I of the environment's own
                MPPI planner (``rtmr.envs.glide.planners``; static), also what the registered
                ``mppi`` planner uses here.
        """
        check_int("num_obstacles", num_obstacles, 0)
        require(is_int(view_size) and view_size >= 4 and view_size % 2 == 0, "view_size", view_size,
                "an even integer >= 4 (pixels)")
        check_capacity(plan_capacity)
        require(plan_view in PLAN_VIEWS, "plan_view", plan_view, f"one of {', '.join(PLAN_VIEWS)}")
        check_int("start_candidates", start_candidates, 1)
        self.arena = Arena()
        self.num_obstacles = num_obstacles
        self.view_size = view_size
        self.plan_capacity = plan_capacity
        self.plan_view = plan_view
        self.start_candidates = start_candidates
        self.plan_samples = check_int("plan_samples", plan_samples, 1)
        self.plan_horizon = check_int("plan_horizon", plan_horizon, 1)
        self.plan_iterations = check_int("plan_iterations", plan_iterations, 1)
        self.walls = observation.wall_boxes(self.arena, view_size * observation.PIXEL)
        self.own_planner = MPPI()  # its sizes are this environment's plan_* settings
        self.own_planner.check(self)

    # --- the Environment contract ------------------------------------------------------------

    def default_params(self, **settings: Any) -> GlideParams:
        """Validated traced params: ``GlideConfig(**settings).params()``."""
        return self.config_class(**settings).params()

    def init(self, key: jax.Array, params: GlideParams) -> GlideState:
        return generator.start_state(key, self.arena, self.num_obstacles, self.start_candidates, params)

    def transition(self, key: jax.Array, state: GlideState, action: jax.Array, params: GlideParams) -> Transition:
        arena = self.arena
        key_goal, key_obstacles = jax.random.split(key)
        delta = dynamics.control_delta(action, state.velocity, params.acceleration)
        agent, velocity = dynamics.glide(state.agent, state.velocity, delta, params.max_speed)
        goal = dynamics.drift_step(key_goal, state.goal, *arena.free_box(arena.goal_radius), params.goal_speed,
                                   params.goal_move_prob, params.goal_move_min, params.goal_move_max)
        obstacles = dynamics.drift_step(key_obstacles, state.obstacles, *arena.free_box(arena.obstacle_radius),
                                        params.obstacle_speed, params.obstacle_move_prob, params.obstacle_move_min,
                                        params.obstacle_move_max)

        # The free box is convex and the agent started the step inside it, so the end decides.
        wall = ~dynamics.inside(agent, *arena.free_box(arena.agent_radius))
        gaps = dynamics.closest_approach(state.agent, agent, state.obstacles.position, obstacles.position)  # [K]
        collision = wall | jnp.any(gaps < arena.agent_radius + arena.obstacle_radius)
        reached = dynamics.closest_approach(state.agent, agent, state.goal.position, goal.position) < (
            arena.agent_radius + arena.goal_radius)
        success = reached & ~collision
        terminated = collision | reached
        t = state.t + 1
        truncated = ~terminated & (t >= params.horizon)

        before = jnp.linalg.norm(state.agent - goal.position)
        progress = params.progress_weight * (before - jnp.linalg.norm(agent - goal.position)) / arena.size
        reward, counters = episode.step_counters(state, t, success, collision, truncated, progress, params)
        new = state.replace(agent=agent, velocity=velocity, goal=goal, obstacles=obstacles,
                            previous_obstacles=state.obstacles.position, **counters)
        return Transition(state=new, reward=reward, terminated=terminated, truncated=truncated)

    def metrics(self, state: GlideState) -> dict[str, jax.Array]:
        return episode.metrics(state)

    # --- declarations ------------------------------------------------------------------------

    def observation_spec(self) -> ObservationSpec:
        """image [N, N, 5] uint8 (``observation.CHANNELS``), vector [2] float32."""
        n = self.view_size
        return ObservationSpec(image=(n, n, len(observation.CHANNELS)), vector=(2,), channels=observation.CHANNELS)

    def avoid_action(self, state: GlideState, obs: ImageAndVector) -> jax.Array:
        """Avoid Obstacles While Waiting's control: accelerate directly away from the nearest disk
        in view, along the axis of the larger offset (x on ties); Stay (brake) when none is in
        view. Reads the state (the disks' centres), not the image."""
        del obs
        positions = state.obstacles.position
        if positions.shape[0] == 0:
            return jnp.int32(STAY)
        offset = state.agent - positions  # [K, 2] from each disk to the agent
        seen = observation.in_view(state.agent, positions, self.arena.obstacle_radius, self.view_size)
        nearest = jnp.argmin(jnp.where(seen, jnp.sum(offset**2, axis=-1), jnp.inf))
        dx, dy = offset[nearest, 0], offset[nearest, 1]
        away = jnp.where(jnp.abs(dx) >= jnp.abs(dy), jnp.where(dx >= 0, RIGHT, LEFT), jnp.where(dy >= 0, DOWN, UP))
        return jnp.where(jnp.any(seen), away, STAY).astype(jnp.int32)

    # --- planner and observation -------------------------------------------------------------

    def empty_plan(self) -> Plan:
        return empty_plan(self.plan_capacity)

    def plan(self, state: GlideState, params: GlideParams) -> Plan:
        """f(s): MPPI from ``state`` under the constant-velocity model (``planners``), with this
        environment's ``plan_samples``, ``plan_horizon`` and ``plan_iterations``."""
        return self.own_planner.plan(self, state, params)

    def draw(self, state: GlideState, plan: Plan, params: GlideParams) -> ImageAndVector:
        """The observation with ``plan`` drawn in (``observation.draw``)."""
        if self.plan_view == "ahead":
            plan = plan_ahead(plan, state.agent)
        return observation.draw(self.arena, self.walls, state, plan, params, self.view_size)
