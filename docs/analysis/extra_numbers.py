"""The numbers of docs/analysis.md that are not in summary.md, read from the records of
``rtmr analyze`` (run it first; see docs/analysis.md for the commands). Usage:

    python docs/analysis/extra_numbers.py results/analysis
"""

import sys
from pathlib import Path

import numpy as np

from rtmr.analysis.records import read_table

CONTROLS = ("Up", "Down", "Right", "Left", "Stay")


def main(root: Path) -> None:
    for mode, tag in (("sampled", "sampled"), ("deterministic", "det")):
        for method in ("full", "fixed-20", "freeze"):
            label = f"quick-wh-{method}-s0-d20-{tag}"
            s = read_table(root / mode / f"steps-{label}.csv.gz")
            e = read_table(root / mode / f"episodes-{label}.csv.gz")
            length = e["length"][s["episode"].astype(int)]
            last = (s["outcome"] == "timeout") & (s["t"] >= length - 50)
            controls = np.bincount(s["control"][last].astype(int), minlength=5) / max(last.sum(), 1)
            print(f"{method} ({mode}): time-outs' last 50 steps: goal in view {np.mean(s['goal_in_view'][last]):.0%}, "
                  "controls " + ", ".join(f"{c} {p:.0%}" for c, p in zip(CONTROLS, controls)))
            discard = s["discard"] == 1
            if discard.any():
                print(f"  w at a discarding request: median {np.median(s['wait'][discard]):.0f}")
            if method == "full" and mode == "sampled":
                p = s["p_request"]
                for name, sel in (("no plan yet", s["has_plan"] == 0), ("with a plan", s["has_plan"] == 1),
                                  ("waiting (w > 0)", s["wait"] > 0), ("not waiting", s["wait"] == 0),
                                  ("goal in view", s["goal_in_view"] == 1),
                                  ("goal not in view", s["goal_in_view"] == 0),
                                  ("obstacle < 8 units", s["obstacle_distance"] < 8),
                                  ("obstacle >= 16 units", s["obstacle_distance"] >= 16)):
                    print(f"  mean P(request) | {name}: {p[sel].mean():.4f} ({sel.sum()} steps)")
                rate = s["request"][s["wait"] > 0].mean()
                print(f"  request rate while waiting {rate:.4f} per step; a memoryless head at that rate "
                      f"discards 1 - (1 - rate)^20 = {1 - (1 - rate) ** 20:.0%} of its requests at δ = 20 "
                      "(in episodes that go on)")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "analysis"))
