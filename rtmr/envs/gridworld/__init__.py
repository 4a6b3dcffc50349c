"""What the paper's two gridworlds share: geometry, motion, observation, planner, base class."""

from rtmr.envs.gridworld.env import GridWorld
from rtmr.envs.gridworld.observation import CHANNELS
from rtmr.envs.gridworld.types import GridWorldParams, GridWorldState

__all__ = ["CHANNELS", "GridWorld", "GridWorldParams", "GridWorldState"]
