"""What the paper's two gridworlds share: geometry, motion, observation, start states
(``generator``), the planner lattice (``lattice``), settings and state (``types``), base class (``env``)."""

from rtmr.envs.gridworld.env import GridWorld
from rtmr.envs.gridworld.observation import CHANNELS
from rtmr.envs.gridworld.types import GridWorldConfig, GridWorldParams, GridWorldState

__all__ = ["CHANNELS", "GridWorld", "GridWorldConfig", "GridWorldParams", "GridWorldState"]
