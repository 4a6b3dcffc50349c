"""State and tunable parameters shared by the gridworlds (Warehouse, Evade)."""

from __future__ import annotations

from typing import Any

import jax
from flax import struct

from rtmr.envs.gridworld.motion import Burst


@struct.dataclass
class GridWorldParams:
    """Tunable (traced) settings shared by both gridworlds; defaults are the paper's Table 4."""

    horizon: jax.Array  # [] int32, steps before truncation (Table 4: 500)
    goal_move_prob: jax.Array  # [] float32, P(an idle goal starts moving) per step (Table 4: 0.25)
    goal_move_min: jax.Array  # [] int32, shortest goal burst, steps
    goal_move_max: jax.Array  # [] int32, longest goal burst, steps
    success_reward: jax.Array  # [] float32, R_e on reaching the goal without collision
    collision_reward: jax.Array  # [] float32, R_e on touching an obstacle (a penalty: <= 0)
    progress_weight: jax.Array  # [] float32, scale of the progress term (the agent's approach to the goal); 0 = off
    start_distance: jax.Array  # [] float32, least agent-goal centre distance at reset, units
    obstacle_clearance: jax.Array  # [] float32, least agent-obstacle centre distance at reset, units
    plan_margin: jax.Array  # [] int32, units the planner keeps between the agent and obstacles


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
