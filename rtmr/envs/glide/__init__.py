"""Glide: a point mass with inertia among drifting disks, planned for by MPPI (``docs/environments.md``)."""

from rtmr.envs.glide.env import Glide
from rtmr.envs.glide.observation import CHANNELS
from rtmr.envs.glide.planners import MPPI
from rtmr.envs.glide.types import Arena, Drift, GlideConfig, GlideParams, GlideState

__all__ = ["Arena", "CHANNELS", "Drift", "Glide", "GlideConfig", "GlideParams", "GlideState", "MPPI"]
