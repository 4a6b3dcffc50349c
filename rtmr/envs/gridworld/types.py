"""Settings, traced params and state of the gridworlds (Warehouse, Evade).

``GridWorldConfig`` is the one place the tunable settings are named, defaulted (the paper's
Table 4 where it gives a value), documented and validated; ``config.params()`` is the traced
``GridWorldParams`` that ``jax.jit`` sees, so one compiled step serves every value. An
environment's ``default_params(**settings)`` is ``config_class(**settings).params()``. The
reasoning behind the defaults: ``docs/environments.md``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
from flax import struct

from rtmr.core.validation import TunableConfig, check_int, check_number, ordered
from rtmr.envs.gridworld.motion import Burst


@struct.dataclass
class GridWorldParams:
    """Tunable (traced) settings shared by both gridworlds; the fields of ``GridWorldConfig``."""

    horizon: jax.Array  # [] int32
    goal_move_prob: jax.Array  # [] float32
    goal_move_min: jax.Array  # [] int32
    goal_move_max: jax.Array  # [] int32
    success_reward: jax.Array  # [] float32
    collision_reward: jax.Array  # [] float32
    progress_weight: jax.Array  # [] float32
    collision_refund: jax.Array  # [] float32
    start_distance: jax.Array  # [] float32
    obstacle_clearance: jax.Array  # [] float32
    plan_margin: jax.Array  # [] int32


@dataclasses.dataclass(frozen=True)
class GridWorldConfig(TunableConfig):
    """The tunable settings of a gridworld, validated on construction (``ConfigError`` naming the
    field). Integer fields become [] int32 params, number fields [] float32."""

    params_class: ClassVar[type] = GridWorldParams

    horizon: int = 500
    """Steps before the episode is truncated (Table 4: 500)."""
    goal_move_prob: float = 0.25
    """P(an idle goal starts a burst) per step (Table 4: 0.25)."""
    goal_move_min: int = 10
    """Shortest goal burst, steps (Table 4: Warehouse 10, Evade 5)."""
    goal_move_max: int = 20
    """Longest goal burst, steps, >= ``goal_move_min`` (Table 4: Warehouse 20, Evade 10)."""
    success_reward: float = 1.0
    """R_e on reaching the goal without collision."""
    collision_reward: float = -1.0
    """R_e on touching an obstacle (a penalty: <= 0)."""
    progress_weight: float = 4.0
    """Scale of the progress term (the agent's approach to the goal); 0 turns it off."""
    collision_refund: float = 0.0
    """Fraction in [0, 1] of the episode's net progress reward (when positive) taken back on a
    collision; 1 makes a collision's return ``collision_reward`` whatever progress came before, so
    a collision is never better than a time-out (``docs/environments.md``)."""
    start_distance: float = 48.0
    """Least agent-goal centre distance at reset, units (when a candidate allows it)."""
    obstacle_clearance: float = 16.0
    """Least agent-obstacle centre distance at reset, units (when a candidate allows it)."""
    plan_margin: int = 2
    """Units the planner keeps between the agent and the obstacles."""

    def __post_init__(self) -> None:
        self._set("horizon", check_int("horizon", self.horizon, 1))
        self._set("goal_move_prob", check_number("goal_move_prob", self.goal_move_prob, 0.0, 1.0))
        self._set("goal_move_min", check_int("goal_move_min", self.goal_move_min, 1))
        self._set("goal_move_max", check_int("goal_move_max", self.goal_move_max, 1))
        self._set("success_reward", check_number("success_reward", self.success_reward))
        self._set("collision_reward", check_number("collision_reward", self.collision_reward, None, 0.0))
        self._set("progress_weight", check_number("progress_weight", self.progress_weight, 0.0))
        self._set("collision_refund", check_number("collision_refund", self.collision_refund, 0.0, 1.0))
        self._set("start_distance", check_number("start_distance", self.start_distance, 0.0))
        self._set("obstacle_clearance", check_number("obstacle_clearance", self.obstacle_clearance, 0.0))
        self._set("plan_margin", check_int("plan_margin", self.plan_margin, 0))
        ordered(self, "goal_move_min", "goal_move_max")



@struct.dataclass
class GridWorldState:
    """The environment state s^e of a gridworld."""

    agent: jax.Array  # [2] int32 (x, y) centre of the agent's 4 × 4 square, world units
    goal: Burst  # the goal: position [2] int32 centre, direction [] int32, remaining [] int32
    obstacles: Any  # the environment's obstacle state; its ``position`` is [K, 2] int32 centres
    previous_obstacles: jax.Array  # [K, 2] int32 obstacle centres one step earlier
    t: jax.Array  # [] int32 steps taken this episode
    success: jax.Array  # [] bool the episode ended by reaching the goal (without collision)
    collision: jax.Array  # [] bool the episode ended by touching an obstacle
    timeout: jax.Array  # [] bool the episode was truncated at the horizon
    episode_return: jax.Array  # [] float32 sum of R_e this episode
    episode_progress: jax.Array  # [] float32 sum of the progress term this episode (before any refund)
