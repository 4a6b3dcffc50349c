"""The environment a training config names: ``rtmr.make`` with the config's settings."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import rtmr
from rtmr.core import delays

if TYPE_CHECKING:  # the config module is above this one
    from rtmr.train.config import EnvConfig, TrainConfig


def resolve_env(env: EnvConfig) -> EnvConfig:
    """``env`` with its canonical name (refused with the registered names if unknown)."""
    from rtmr import registry

    return dataclasses.replace(env, name=registry.canonical(env.name), options=dict(env.options))


def with_delay(params: Any, delay: int) -> Any:
    """Real-time params at a fixed δ (traced: no recompilation)."""
    return params.replace(delay=delays.fixed(delay))


def build_env(config: TrainConfig, delay: int | None = None):
    """``(env, params)`` of ``config`` at ``delay`` (default: the first stage's δ)."""
    e = config.env
    delay = config.curriculum.stages[0].delay if delay is None else delay
    return rtmr.make(e.name, delay=delay, plan_cost=e.plan_cost, **e.options)
