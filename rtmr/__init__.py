"""rtmr: reinforcement learning agents that act in real time while a slow planner thinks."""

__version__ = "0.1.0"
