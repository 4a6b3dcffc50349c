"""Checks for user-given settings, one set for the whole package.

Every refusal is a ``ConfigError`` whose message names the field, the value and what is allowed:
``horizon=0 is not allowed: horizon must be an integer >= 1``. Integers include numpy integers and
exclude ``bool``; numbers are finite reals (numpy scalars included, ``bool`` excluded).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np


class ConfigError(Exception):
    """A configuration value is out of range, unknown or inconsistent.

    Deliberately not a ``ValueError``: tyro turns a ``ValueError`` raised while it builds a config
    into its own error box, and the command line reports every refused value the same way
    (``rtmr SUB: error: ...``, ``rtmr.cli``)."""


def require(ok: bool, field: str, value: Any, allowed: str) -> None:
    """Raise ``ConfigError`` naming ``field``, its ``value`` and what is allowed, unless ``ok``."""
    if not ok:
        raise ConfigError(f"{field}={value!r} is not allowed: {field} must be {allowed}")


def is_int(value: Any) -> bool:
    """A Python or numpy integer, not a ``bool``."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def is_number(value: Any) -> bool:
    """A finite Python or numpy real number, not a ``bool``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return False
    return math.isfinite(float(value))


def check_int(field: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an ``int`` if it is an integer in ``[low, high]`` (``high=None``: no upper bound)."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
    require(is_int(value) and value >= low and (high is None or value <= high), field, value, allowed)
    return int(value)


def check_number(
    field: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a ``float`` if it is a finite number within the bounds (``None``: unbounded;
    ``*_open``: the bound itself is excluded)."""
    ok = is_number(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if low is not None and high is not None:
        allowed = f"a number in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    elif low is not None:
        allowed = f"a number {'>' if low_open else '>='} {low}"
    elif high is not None:
        allowed = f"a number {'<' if high_open else '<='} {high}"
    else:
        allowed = "a finite number"
    require(bool(ok), field, value, allowed)
    return float(value)


def ordered(config: Any, low: str, high: str) -> None:
    """Refuse ``config.<high>`` below ``config.<low>`` (a range such as a burst's durations)."""
    lo, hi = getattr(config, low), getattr(config, high)
    require(hi >= lo, high, hi, f"an integer >= {low} ({lo})")


@dataclasses.dataclass(frozen=True)
class TunableConfig:
    """Base of an environment's tunable settings: a frozen dataclass whose ``__post_init__``
    (the subclass's) validates each field and stores it with ``_set``; ``params()`` turns the
    fields into the traced params dataclass ``params_class``."""

    params_class: ClassVar[type]

    def _set(self, field: str, value: Any) -> None:
        """Store the validated (plain ``int`` or ``float``) value of ``field``."""
        object.__setattr__(self, field, value)

    def params(self) -> Any:
        """The traced params (``params_class``): fields declared ``int`` as [] int32, the others
        [] float32."""
        import jax.numpy as jnp

        return self.params_class(**{
            f.name: (jnp.int32 if f.type in (int, "int") else jnp.float32)(getattr(self, f.name))
            for f in dataclasses.fields(self)
        })
