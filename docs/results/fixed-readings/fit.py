"""Which reading of Fixed Frequency (N) fits the paper's plan counts? Prints JSON and a Markdown table.

    python docs/results/fixed-readings/fit.py

Criterion, fixed before the fit was run: a reading's plans per episode come from its schedule alone
(the schedule decides every request); for one episode length L shared by the four intervals of a
table (the "matched episode length"), the reading whose counts are closest to the paper's
Fixed (10), (20), (40), (80) counts (least squares over L = 20 .. 500) in both Table 1 and Table 2
is the default. The counts are exact: the schedules are stepped through the real method code
(``rtmr.train.methods.scheduled_request``) on a plain wait counter with δ = 20, as in the paper's
evaluation.

That criterion tied (integer counts at one length cannot tell the readings apart: both reach
4 / 3 / 3 / 2), so a second one was written down before it was computed: episode lengths spread
uniformly over [L/2, 3L/2] (real episodes vary in length), L shared by the four intervals of a
table, expected counts, least squares over L = 20 .. 300. Both are printed.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np

from rtmr.results.paper import PAPER_TABLES
from rtmr.train.methods import scheduled_request

DELAY = 20
INTERVALS = (10, 20, 40, 80)
READINGS = {"arrival (fixed-N)": "fixed-{n}", "clock (fixed-clock-N)": "fixed-clock-{n}"}


def request_times(method: str, length: int, delay: int = DELAY) -> list[int]:
    """The steps t < length at which ``method``'s schedule requests, with the wrapper's wait rules."""
    wait, plan_age, times = 0, 0, []
    for t in range(length):
        state = SimpleNamespace(t=np.int32(t), wait=np.int32(wait), plan_age=np.int32(plan_age))
        request = bool(scheduled_request(method, state))
        delivered = not request and wait == 1
        plan_age = 0 if delivered else plan_age + 1
        wait = delay if request else max(wait - 1, 0)
        if request:
            times.append(t)
    return times


def spread_counts(pattern: str, mean_length: int, cache: dict) -> np.ndarray:
    """Expected plans per episode for lengths uniform on [L/2, 3L/2], per interval."""
    lo, hi = max(1, mean_length // 2), (3 * mean_length) // 2
    out = []
    for n in INTERVALS:
        key = (pattern, n)
        if key not in cache:
            times = np.array(request_times(pattern.format(n=n), 2000))
            cache[key] = times
        times = cache[key]
        out.append(np.mean([(times < L).sum() for L in range(lo, hi + 1)]))
    return np.array(out)


def main() -> None:
    lengths = np.arange(20, 501)
    out = {}
    rows, spread_rows = [], []
    cache: dict = {}
    for env, table in PAPER_TABLES.items():
        paper = np.array([table[f"fixed-{n}"][4] for n in INTERVALS])
        for reading, pattern in READINGS.items():
            counts = np.array([[len(request_times(pattern.format(n=n), int(L))) for n in INTERVALS] for L in lengths])
            err = ((counts - paper) ** 2).sum(axis=1)
            best = int(np.argmin(err))
            out.setdefault(env, {})[reading] = {
                "best_length": int(lengths[best]),
                "counts_at_best": counts[best].tolist(),
                "paper": paper.tolist(),
                "squared_error": float(err[best]),
            }
            rows.append(f"| {env} | {reading} | {lengths[best]} | "
                        + " / ".join(str(c) for c in counts[best]) + " | "
                        + " / ".join(f"{p:.2f}" for p in paper) + f" | {err[best]:.2f} |")
            means = np.arange(20, 301)
            expected = np.array([spread_counts(pattern, int(m), cache) for m in means])
            err2 = ((expected - paper) ** 2).sum(axis=1)
            b2 = int(np.argmin(err2))
            out[env][reading]["spread"] = {"best_mean_length": int(means[b2]), "counts": expected[b2].round(3).tolist(),
                                           "squared_error": float(err2[b2])}
            spread_rows.append(f"| {env} | {reading} | {means[b2]} | "
                               + " / ".join(f"{c:.2f}" for c in expected[b2]) + " | "
                               + " / ".join(f"{p:.2f}" for p in paper) + f" | {err2[b2]:.3f} |")
    print(json.dumps(out, indent=2))
    print("\n| table | reading | best matched length L | plans at L: F10 / F20 / F40 / F80 | paper | squared error |")
    print("|---|---|---:|---|---|---:|")
    print("\n".join(rows))
    print("\n| table | reading | best mean length L (lengths uniform on [L/2, 3L/2]) | expected plans: F10 / F20 / F40 / F80 | paper | squared error |")
    print("|---|---|---:|---|---|---:|")
    print("\n".join(spread_rows))


if __name__ == "__main__":
    main()
