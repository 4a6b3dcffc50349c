"""The arena, settings, traced params and state of Glide.

``Arena`` is the static geometry (world size, wall thickness, radii): plain Python floats that
the environment, its observation and its planner share. ``GlideConfig`` is the one place the
tunable settings are named, defaulted (Table 4's scale where the paper gives one), documented and
validated; ``config.params()`` is the traced ``GlideParams`` that ``jax.jit`` sees, so one
compiled step serves every value. The reasons for the defaults: ``docs/environments.md``, "Glide".

Coordinates are image-style world units, as in the gridworlds: x grows to the right, y downwards.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
from flax import struct

from rtmr.core.validation import TunableConfig, check_int, check_number, ordered


@dataclasses.dataclass(frozen=True)
class Arena:
    """Static geometry (Python floats, world units). Walls fill the band of ``wall`` units inside
    the world's border, and everything outside the world reads as wall."""

    size: float = 160.0  # side of the square world (Table 4: 160 × 160)
    wall: float = 2.0  # thickness of the border walls (the gridworlds' one 2-unit cell)
    agent_radius: float = 2.0  # the agent's disk (the gridworlds' 4 × 4 square)
    goal_radius: float = 2.0  # the goal's disk (Table 4's 4 × 4 goal)
    obstacle_radius: float = 6.0  # the moving disks (Table 4's Evade blobs: radius 6)

    def free_box(self, radius: float) -> tuple[float, float]:
        """(low, high): the centres at which a disk of ``radius`` overlaps no wall, on both axes
        (contact is strict: a disk touching the wall does not overlap it)."""
        return self.wall + radius, self.size - self.wall - radius


@struct.dataclass
class GlideParams:
    """Tunable (traced) settings of Glide: the fields of ``GlideConfig``."""

    horizon: jax.Array  # [] int32
    max_speed: jax.Array  # [] float32, units/step
    acceleration: jax.Array  # [] float32, units/step², per control
    goal_speed: jax.Array  # [] float32, units/step
    goal_move_prob: jax.Array  # [] float32
    goal_move_min: jax.Array  # [] int32
    goal_move_max: jax.Array  # [] int32
    obstacle_speed: jax.Array  # [] float32, units/step
    obstacle_move_prob: jax.Array  # [] float32
    obstacle_move_min: jax.Array  # [] int32
    obstacle_move_max: jax.Array  # [] int32
    success_reward: jax.Array  # [] float32
    collision_reward: jax.Array  # [] float32
    progress_weight: jax.Array  # [] float32
    collision_refund: jax.Array  # [] float32
    start_distance: jax.Array  # [] float32
    obstacle_clearance: jax.Array  # [] float32
    plan_margin: jax.Array  # [] float32


@dataclasses.dataclass(frozen=True)
class GlideConfig(TunableConfig):
    """Glide's tunable settings, validated on construction (``ConfigError`` naming the field).
    Integer fields become [] int32 params, number fields [] float32."""

    params_class: ClassVar[type] = GlideParams

    horizon: int = 500
    """Steps before the episode is truncated (Table 4: 500)."""
    max_speed: float = 2.0
    """The agent's top speed, units/step (Table 4's agent speed: 2)."""
    acceleration: float = 0.5
    """Speed change per step of a control, units/step² (rest to top speed in 4 steps, and the
    braking Stay from top speed to rest in 4 steps over 3 units)."""
    goal_speed: float = 1.0
    """The goal's speed in a burst, units/step (Table 4: 1)."""
    goal_move_prob: float = 0.25
    """P(an idle goal starts a burst) per step (Table 4: 0.25)."""
    goal_move_min: int = 5
    """Shortest goal burst, steps (Table 4, Evade: 5)."""
    goal_move_max: int = 10
    """Longest goal burst, steps, >= ``goal_move_min`` (Table 4, Evade: 10)."""
    obstacle_speed: float = 1.0
    """A disk's speed in a burst, units/step (Table 4: 1)."""
    obstacle_move_prob: float = 0.25
    """P(an idle disk starts a burst) per step (Table 4, Evade: 0.25)."""
    obstacle_move_min: int = 5
    """Shortest disk burst, steps (Table 4, Evade: 5)."""
    obstacle_move_max: int = 20
    """Longest disk burst, steps, >= ``obstacle_move_min`` (Table 4, Evade: 20)."""
    success_reward: float = 1.0
    """R_e on reaching the goal without collision."""
    collision_reward: float = -1.0
    """R_e on touching a disk or a wall (a penalty: <= 0)."""
    progress_weight: float = 4.0
    """Scale of the progress term (the agent's approach to the goal), as the gridworlds'; 0 turns
    it off."""
    collision_refund: float = 1.0
    """Fraction in [0, 1] of the episode's net progress reward (when positive) taken back on a
    collision (the gridworlds' v2 default: a collision never pays better than a time-out)."""
    start_distance: float = 48.0
    """Least agent-goal centre distance at reset, units (when a candidate allows it)."""
    obstacle_clearance: float = 16.0
    """Least agent-disk centre distance at reset, units (when a candidate allows it)."""
    plan_margin: float = 2.0
    """Units the planner keeps between the agent and the disks and walls."""

    def __post_init__(self) -> None:
        self._set("horizon", check_int("horizon", self.horizon, 1))
        self._set("max_speed", check_number("max_speed", self.max_speed, 0.0, low_open=True))
        self._set("acceleration", check_number("acceleration", self.acceleration, 0.0, low_open=True))
        for name in ("goal_speed", "obstacle_speed"):
            self._set(name, check_number(name, getattr(self, name), 0.0))
        for name in ("goal_move_prob", "obstacle_move_prob"):
            self._set(name, check_number(name, getattr(self, name), 0.0, 1.0))
        for name in ("goal_move_min", "goal_move_max", "obstacle_move_min", "obstacle_move_max"):
            self._set(name, check_int(name, getattr(self, name), 1))
        self._set("success_reward", check_number("success_reward", self.success_reward))
        self._set("collision_reward", check_number("collision_reward", self.collision_reward, None, 0.0))
        self._set("progress_weight", check_number("progress_weight", self.progress_weight, 0.0))
        self._set("collision_refund", check_number("collision_refund", self.collision_refund, 0.0, 1.0))
        self._set("start_distance", check_number("start_distance", self.start_distance, 0.0))
        self._set("obstacle_clearance", check_number("obstacle_clearance", self.obstacle_clearance, 0.0))
        self._set("plan_margin", check_number("plan_margin", self.plan_margin, 0.0))
        ordered(self, "goal_move_min", "goal_move_max")
        ordered(self, "obstacle_move_min", "obstacle_move_max")


@struct.dataclass
class Drift:
    """Disks (or the goal) that drift in bursts: one mover (``[]``-shaped fields) or K (``[K]``)."""

    position: jax.Array  # [..., 2] float32 (x, y) centres, world units
    heading: jax.Array  # [..., 2] float32 unit vector of the current (or last) burst
    remaining: jax.Array  # [...] int32 steps of the current burst still to move; 0 when idle


@struct.dataclass
class GlideState:
    """The environment state s^e of Glide. Field names follow the gridworlds' (``agent``,
    ``goal.position``, ``obstacles.position``, ``previous_obstacles``), so code that reads those
    (the scripted plan follower) reads Glide too."""

    agent: jax.Array  # [2] float32 (x, y) centre of the agent's disk, world units
    velocity: jax.Array  # [2] float32 the agent's velocity, units/step (its move on the last step)
    goal: Drift  # the goal: position [2], heading [2], remaining []
    obstacles: Drift  # the K disks: position [K, 2], heading [K, 2], remaining [K]
    previous_obstacles: jax.Array  # [K, 2] float32 disk centres one step earlier
    seed: jax.Array  # [] uint32 drawn at reset: the planner's randomness is fold_in(key(seed), t)
    t: jax.Array  # [] int32 steps taken this episode
    success: jax.Array  # [] bool the episode ended by reaching the goal (without collision)
    collision: jax.Array  # [] bool the episode ended by touching a disk or a wall
    timeout: jax.Array  # [] bool the episode was truncated at the horizon
    episode_return: jax.Array  # [] float32 sum of R_e this episode
    episode_progress: jax.Array  # [] float32 sum of the progress term this episode (before any refund)
