"""A small static maze with a goal: the smallest environment that exercises the real-time wrapper."""

from rtmr.envs.toy_maze.env import ToyMaze, ToyMazeParams, ToyMazeState, DEFAULT_LAYOUT

__all__ = ["ToyMaze", "ToyMazeParams", "ToyMazeState", "DEFAULT_LAYOUT"]
