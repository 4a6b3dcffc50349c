"""Confidence intervals as in the paper: mean ± t_{0.975, n-1} · s / √n over seeds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from flax import struct


@struct.dataclass
class Estimate:
    mean: float
    half_width: float  # of the 95% (or ``confidence``) Student-t interval; nan with one value
    n: int


def mean_ci(values: Sequence[float], confidence: float = 0.95) -> Estimate:
    """Mean and Student-t confidence half-width of ``values`` (one per seed).

    half-width = t_{(1 + confidence) / 2, n − 1} · s / √n with s the sample standard deviation
    (ddof = 1). With a single value the half-width is undefined (nan).
    """
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("mean_ci needs at least one value")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence={confidence} is not allowed: it must be in (0, 1)")
    n = int(x.size)
    if n == 1:
        return Estimate(mean=float(x[0]), half_width=float("nan"), n=1)
    t = stats.t.ppf((1 + confidence) / 2, df=n - 1)
    return Estimate(mean=float(x.mean()), half_width=float(t * x.std(ddof=1) / np.sqrt(n)), n=n)
