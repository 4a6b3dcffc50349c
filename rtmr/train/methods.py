"""Methods: which part of the joint action is learned, and what fixes the rest (paper, Section 6.3).

A method is a policy wrapper. The policy proposes a joint action ``a = a^c + n a^p`` (n the
environment's controls); the method overrides part of it from the real-time state and the
observation, and the rest is the policy's:

==================  =========================================================================
method              overridden
==================  =========================================================================
``full``            nothing (the paper's method)
``freeze``          while w > 0 the control is the environment's ``stay_action`` ("Freeze While
                    Planning")
``avoid``           while w > 0 the control is the environment's ``avoid_action``, away from the
                    nearest obstacle ("Avoid Obstacles While Waiting"; the gridworlds': directly
                    away from the nearest obstacle pixel in view, ``rtmr.envs.gridworld.observation``)
``fixed-N``         the plan bit, always: a request on the episode's first step and N steps after
                    each plan arrives ("Fixed Frequency (N, after arrival)")
``fixed-literal-N`` the plan bit, always: a request whenever t % N == 0
``fixed-clock-N``   the plan bit, always: a request whenever t % N == 0 and no computation is in
                    progress (w = 0); the paper's "Fixed Frequency (N)" in the tables
``never``           the plan bit, always 0: plain RL with the same network and wrapper, the
                    planner off (not one of the paper's methods; a reference for a new
                    environment, e.g. ``docs/results/navix/``)
==================  =========================================================================

The three readings of "a fixed replanning frequency", and why the tables use the clock one:
``docs/training.md``.

Training uses the same functions as evaluation: ``apply_method`` for the action that is executed
and ``learned_components`` for which parts of it the policy chose (PPO's log-probabilities count
only those, ``rtmr.train.distribution``).

**One compiled program for every method:** the functions below take a ``Method`` or its traced
``MethodCode`` (``method.code()``) and select every override by the code, so all methods share one
compiled program (``docs/training.md``).

What each method needs from an environment: Freeze a declared ``stay_action``, Avoid a declared
``avoid_action``; ``full`` and the fixed schedules nothing beyond the contract. ``check_method``
refuses the others with the declaration that is missing.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rtmr.core.validation import ConfigError

KINDS = ("full", "freeze", "avoid", "fixed", "fixed-literal", "fixed-clock", "never")
#: The forms ``parse_method`` accepts, for error messages and the command line.
FORMS = ("full", "freeze", "avoid", "fixed-N", "fixed-literal-N", "fixed-clock-N", "never")
#: The paper's fixed-frequency intervals.
PAPER_INTERVALS = (10, 20, 40, 80)


@dataclasses.dataclass(frozen=True)
class Method:
    """A parsed method; static (a Python value, not traced)."""

    kind: str  # one of KINDS
    interval: int = 0  # N for the fixed kinds, else 0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ConfigError(f"method kind={self.kind!r} is not allowed: kind must be one of {', '.join(KINDS)}")
        fixed = self.kind.startswith("fixed")
        if fixed and not (isinstance(self.interval, int) and self.interval >= 1):
            raise ConfigError(f"method interval={self.interval!r} is not allowed: N must be an integer >= 1")
        if not fixed and self.interval != 0:
            raise ConfigError(f"method interval={self.interval!r} is not allowed: only fixed methods take an N")

    def __str__(self) -> str:
        return f"{self.kind}-{self.interval}" if self.kind.startswith("fixed") else self.kind

    @property
    def label(self) -> str:
        """The paper's name for the method (Tables 1 and 2): "Freeze While Planning", ..."""
        if self.kind in _LABELS:
            return _LABELS[self.kind]
        suffix = _READING_SUFFIX.get(self.kind, "")
        return f"Fixed Frequency ({self.interval}{suffix})"

    @property
    def short_label(self) -> str:
        """A short name for tables and legends: "Freeze", "Avoid", "Full", "Never", "Fixed (20)"
        (the other readings of Fixed Frequency (N) add theirs: "Fixed (20, literal)")."""
        if self.kind in _LABELS:
            return self.kind.capitalize()
        suffix = _READING_SUFFIX.get(self.kind, "")
        return f"Fixed ({self.interval}{suffix})"

    def code(self) -> "MethodCode":
        """The traced form: the kind's index in ``KINDS`` and N (0 for the unscheduled kinds)."""
        return MethodCode(kind=jnp.int32(KINDS.index(self.kind)), interval=jnp.int32(self.interval))


@struct.dataclass
class MethodCode:
    """A method as arrays, so that it can be an argument of a jitted function."""

    kind: jax.Array  # [] int32, index into KINDS
    interval: jax.Array  # [] int32, N of the fixed kinds, else 0


def as_code(method: "Method | MethodCode | str") -> MethodCode:
    """``MethodCode`` of a method in any of its forms."""
    if isinstance(method, MethodCode):
        return method
    return parse_method(method).code()


def parse_method(text: str | Method) -> Method:
    """``"full"``, ``"freeze"``, ``"avoid"``, ``"fixed-10"``, ``"fixed-literal-10"`` -> ``Method``."""
    if isinstance(text, Method):
        return text
    name = str(text).strip().lower()
    if name in ("full", "freeze", "avoid", "never"):
        return Method(name)
    match = re.fullmatch(r"(fixed|fixed-literal|fixed-clock)-(\d+)", name)
    if match and int(match.group(2)) >= 1:
        return Method(match.group(1), int(match.group(2)))
    raise ConfigError(
        f"method={text!r} is not allowed: method must be one of {', '.join(FORMS)} (N an integer >= 1, "
        f"the paper's N are {', '.join(map(str, PAPER_INTERVALS))})"
    )


def paper_methods() -> tuple[str, ...]:
    """The methods of the paper's Tables 1 and 2, in their order. Fixed Frequency (N) is the clock
    reading ``fixed-clock-N``: its plan counts fit the paper's, the after-arrival reading's do not
    (``docs/results/fixed-readings/``)."""
    return ("freeze", "avoid", *(f"fixed-clock-{n}" for n in PAPER_INTERVALS), "full")


#: How the other readings of Fixed Frequency (N) are told apart from the clock's in a method's name.
_READING_SUFFIX = {"fixed-literal": ", literal", "fixed": ", after arrival"}
_LABELS = {"freeze": "Freeze While Planning", "avoid": "Avoid Obstacles While Waiting", "full": "Full Method",
           "never": "Never Plan"}


def method_label(method: str | Method) -> str:
    """The paper's name of a method; a name that is not a method is returned as it is."""
    try:
        return parse_method(method).label
    except ConfigError:
        return str(method)


def method_order(methods: Sequence[str]) -> list[str]:
    """The paper's row order: Freeze, Avoid, the fixed schedules by N (every reading of Fixed
    Frequency (N) in the paper's place, the clock reading first), ``full``; then anything else
    alphabetically."""
    readings = ("fixed-clock", "fixed", "fixed-literal")

    def key(name: str) -> tuple:
        try:
            m = parse_method(name)
        except ConfigError:
            return (4, 0, 0, name)
        if m.kind in readings:
            return (2, m.interval, readings.index(m.kind), name)
        return ({"freeze": 0, "avoid": 1, "full": 3, "never": 4}[m.kind], 0, 0, name)

    return sorted(methods, key=key)


def scheduled_request(method: Method | MethodCode | str, state: Any) -> jax.Array:
    """The fixed methods' plan bit from the real-time state ([...] bool; meaningful for the fixed
    kinds only)."""
    code = as_code(method)
    n = jnp.maximum(code.interval, 1)
    literal = state.t % n == 0
    # First step of the episode, then N steps after each arrival (plan_age counts from delivery).
    after_arrival = (state.wait == 0) & ((state.t == 0) | (state.plan_age >= n))
    # On the clock, but never restarting a computation in progress (the paper's plan counts fit it).
    clock = literal & (state.wait == 0)
    scheduled = jnp.where(code.kind == KINDS.index("fixed-literal"), literal,
                          jnp.where(code.kind == KINDS.index("fixed-clock"), clock, after_arrival))
    return scheduled & (code.kind != KINDS.index("never"))


def _overrides(code: MethodCode) -> tuple[jax.Array, jax.Array]:
    """(overrides the control while waiting, overrides the plan bit), [] bool each."""
    control = (code.kind == KINDS.index("freeze")) | (code.kind == KINDS.index("avoid"))
    plan = (code.kind == KINDS.index("fixed")) | (code.kind == KINDS.index("fixed-literal")) | (
        code.kind == KINDS.index("fixed-clock")) | (code.kind == KINDS.index("never"))
    return control, plan


def learned_components(method: Method | MethodCode | str, state: Any, observation: Any = None) -> tuple[jax.Array, jax.Array]:
    """Which parts of the joint action the policy chose this step.

    Args:
        method: the method (``Method``, its string form, or a traced ``MethodCode``).
        state: ``RealTimeState``, batched [...] or not.
        observation: unused today (part of the signature so a method may read it).

    Returns:
        (control_learned [...] bool, plan_learned [...] bool).
    """
    del observation
    overrides_control, overrides_plan = _overrides(as_code(method))
    shape = jnp.shape(state.wait)
    control_learned = ~(overrides_control & (state.wait > 0))
    plan_learned = jnp.broadcast_to(~overrides_plan, shape)
    return control_learned, plan_learned


def check_method(method: Method | str, env: Any) -> None:
    """Refuse ``method`` on the real-time ``env`` when the environment lacks what the method needs:
    Freeze a declared ``stay_action``, Avoid a declared ``avoid_action`` (``rtmr.core.interface``)."""
    m = parse_method(method)
    inner = env.env
    if m.kind == "freeze" and inner.stay_action is None:
        raise ConfigError(f"method=freeze is not allowed on {inner.name}: it declares no stay_action (the control "
                          "that keeps the agent in place), which Freeze While Planning holds while waiting")
    if m.kind == "avoid" and inner.avoid_action is None:
        raise ConfigError(f"method=avoid is not allowed on {inner.name}: it declares no avoid_action (how to move "
                          "away from the nearest obstacle), which Avoid Obstacles While Waiting follows while waiting")


def over_batch(fn: Any, lead: tuple[int, ...], *trees: Any) -> jax.Array:
    """``fn`` of one environment applied over the leading ``lead`` axes of ``trees``."""
    if not lead:
        return fn(*trees)
    flat = jax.tree.map(lambda x: x.reshape((-1, *x.shape[len(lead):])), trees)
    return jax.vmap(fn)(*flat).reshape(lead)


def apply_method(method: Method | MethodCode | str, env: Any, state: Any, observation: Any, action: jax.Array) -> jax.Array:
    """The executed joint action: ``action`` with the method's components overridden.

    Jittable; works on single environments and on batches (any matching leading dimensions).

    Args:
        method: the method (``Method``, its string form, or a traced ``MethodCode``).
        env: the ``RealTimeEnv``; its environment's declarations (``num_actions``, ``stay_action``,
            ``avoid_action``) say how a joint action splits and what Freeze and Avoid do. A
            declaration the environment lacks leaves that override out (``check_method`` refuses
            such a method before it runs).
        state: ``RealTimeState`` [...].
        observation: ``RealTimeObservation`` [...].
        action: [...] int32 joint action proposed by the policy.

    Returns:
        [...] int32 joint action.
    """
    code = as_code(method)
    n_control, inner = env.n_control, env.env
    action = jnp.asarray(action, jnp.int32)
    control = action % n_control
    request = action // n_control
    waiting = state.wait > 0
    if inner.stay_action is not None:
        control = jnp.where(waiting & (code.kind == KINDS.index("freeze")), inner.stay_action, control)
    if inner.avoid_action is not None:
        # The avoid rule may read the whole observation: run it only for avoid (a real branch while
        # the code is one method for the whole batch, as in the trainer; a select if methods are vmapped).
        lead = jnp.shape(state.wait)
        control = jax.lax.cond(
            code.kind == KINDS.index("avoid"),
            lambda c: jnp.where(waiting, over_batch(inner.avoid_action, lead, state.env_state, observation.base), c),
            lambda c: c,
            control,
        )
    _, overrides_plan = _overrides(code)
    request = jnp.where(overrides_plan, scheduled_request(code, state).astype(jnp.int32), request)
    return (control + n_control * request).astype(jnp.int32)
