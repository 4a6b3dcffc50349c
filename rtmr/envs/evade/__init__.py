"""Evade: an open area, a moving goal and large randomly moving blobs (paper, Section 6.1)."""

from rtmr.envs.evade.env import BLOB_RADIUS, Evade, EvadeConfig, EvadeParams, EvadeState, open_layout

__all__ = ["BLOB_RADIUS", "Evade", "EvadeConfig", "EvadeParams", "EvadeState", "open_layout"]
