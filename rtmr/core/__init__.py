"""The environment-agnostic part of the paper: the interface, the real-time wrapper, delays, the planner."""
