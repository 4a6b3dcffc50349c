"""A small static maze with a goal: the smallest environment that exercises the real-time wrapper."""

from rtmr.envs.toy_maze.env import DEFAULT_LAYOUT, OPEN_ROOM, ToyMaze, ToyMazeParams, ToyMazeState

__all__ = ["ToyMaze", "ToyMazeParams", "ToyMazeState", "DEFAULT_LAYOUT", "OPEN_ROOM"]
