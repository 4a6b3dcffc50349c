"""The functional environment contract every rtmr environment follows.

An environment is a stateless object whose methods are pure functions of explicit arguments, in
the gymnax manner; the argument order is always ``(key, state, action, params)``:

    reset(key, params)                -> TimeStep
    step(key, state, action, params)  -> TimeStep

``params`` is a frozen dataclass of *tunable* values (delays, costs, probabilities). Its fields
are traced by ``jax.jit``, so one compiled program serves many values. Everything that fixes an
array shape (grid size, number of obstacles, image size) lives on the environment object itself
as plain Python values.

A step is built from three smaller pure functions that every environment implements, so that
wrappers can interleave their own work between them (the real-time wrapper delivers plans between
``transition`` and ``observe``; the vectorised runner resets finished episodes there):

    init(key, params)                       -> state          # a fresh start state
    transition(key, state, action, params)  -> Transition     # dynamics and reward, no observation
    observe(state, params)                  -> observation
    metrics(state)                          -> dict           # running per-episode totals

``batch_transition(keys, states, actions, params)`` is ``transition`` over a leading batch axis;
it defaults to ``jax.vmap(transition)``, and an environment overrides it where a batch can be
stepped more cheaply (the real-time wrapper computes plans only where one is delivered).

Termination (the task ended: success or collision) and truncation (the time limit) are separate
signals. ``metrics`` are running totals for the episode the state belongs to; on the step an
episode ends they are that episode's final values, so trainers and evaluators read them where
``done`` is true without extra bookkeeping.
"""

from __future__ import annotations

from typing import Any, ClassVar, Generic, TypeVar

import jax
import jax.numpy as jnp
from flax import struct

State = TypeVar("State")
Params = TypeVar("Params")

# The five control actions of the paper's Section 5, in its order. Coordinates are image-style:
# x grows to the right, y grows downwards, so Up decreases y.
UP, DOWN, RIGHT, LEFT, STAY = 0, 1, 2, 3, 4
CONTROL_NAMES = ("Up", "Down", "Right", "Left", "Stay")
NUM_CONTROLS = 5
# [5, 2] int32 (dx, dy) per control action.
MOVES = jnp.array([[0, -1], [0, 1], [1, 0], [-1, 0], [0, 0]], dtype=jnp.int32)


@struct.dataclass
class Transition(Generic[State]):
    """What ``Environment.transition`` returns: the next state and the step's signals."""

    state: Any  # the environment's next state
    reward: jax.Array  # [] float32, R_e
    terminated: jax.Array  # [] bool, the task ended (success or failure)
    truncated: jax.Array  # [] bool, the time limit was reached without termination


@struct.dataclass
class TimeStep:
    """What ``reset`` and ``step`` return.

    With automatic reset (``rtmr.core.vector``), ``state`` and ``observation`` belong to the new
    episode while ``reward``, ``terminated``, ``truncated`` and ``metrics`` belong to the step that
    ended the old one.
    """

    state: Any
    observation: Any
    reward: jax.Array  # [] float32
    terminated: jax.Array  # [] bool
    truncated: jax.Array  # [] bool
    metrics: dict[str, jax.Array]  # name -> [] running totals of the current episode

    @property
    def done(self) -> jax.Array:
        """[] bool, the episode ended on this step (terminated or truncated)."""
        return jnp.logical_or(self.terminated, self.truncated)


class Environment(Generic[State, Params]):
    """Base class: subclasses implement ``init``, ``transition``, ``observe`` and ``metrics``."""

    #: number of discrete actions
    num_actions: int
    #: the frozen dataclass of tunable settings that ``default_params(**settings)`` validates and
    #: turns into params, or None where ``default_params``'s keyword parameters are the settings
    #: (``rtmr.make`` routes overrides by either)
    config_class: ClassVar[type | None] = None

    @property
    def name(self) -> str:
        return type(self).__name__

    def default_params(self) -> Params:
        raise NotImplementedError

    def init(self, key: jax.Array, params: Params) -> State:
        raise NotImplementedError

    def transition(self, key: jax.Array, state: State, action: jax.Array, params: Params) -> Transition:
        raise NotImplementedError

    def batch_transition(self, keys: jax.Array, states: State, actions: jax.Array, params: Params) -> Transition:
        """``transition`` over a batch: ``keys``, ``states`` and ``actions`` have a leading [B]
        axis, ``params`` is shared. Default: ``jax.vmap`` of ``transition``."""
        return jax.vmap(self.transition, in_axes=(0, 0, 0, None))(keys, states, actions, params)

    def observe(self, state: State, params: Params) -> Any:
        raise NotImplementedError

    def metrics(self, state: State) -> dict[str, jax.Array]:
        raise NotImplementedError

    def reset(self, key: jax.Array, params: Params) -> TimeStep:
        state = self.init(key, params)
        false = jnp.zeros((), dtype=bool)
        return TimeStep(
            state=state,
            observation=self.observe(state, params),
            reward=jnp.zeros((), jnp.float32),
            terminated=false,
            truncated=false,
            metrics=self.metrics(state),
        )

    def step(self, key: jax.Array, state: State, action: jax.Array, params: Params) -> TimeStep:
        tr = self.transition(key, state, action, params)
        return TimeStep(
            state=tr.state,
            observation=self.observe(tr.state, params),
            reward=tr.reward,
            terminated=tr.terminated,
            truncated=tr.truncated,
            metrics=self.metrics(tr.state),
        )
