"""rtmr: reinforcement learning agents that act in real time while a slow planner thinks."""

from rtmr.registry import make, names, register

__version__ = "0.1.0"
__all__ = ["make", "names", "register", "__version__"]
