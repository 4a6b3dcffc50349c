"""How well ``rtmr screen``'s stand-ins predict trained runs: every world with trained Freeze, Avoid
or Fixed (20) runs at the medium preset in docs/results/runs.csv, screened with the same δ on the
protocol's episodes, the stand-in beside the learned mean (#31, item 2).

    python docs/results/worlds/screen_check.py [EPISODES]   # default 1024; prints Markdown
"""

from __future__ import annotations

import json
import sys
import time

from rtmr.analysis.screen import run_standins
from rtmr.results.report import markdown
from rtmr.results.select import earliest, load

METHODS = ("freeze", "avoid", "fixed-clock-20")


def main(episodes: int) -> str:
    df = earliest(load(["docs/results/runs.csv"]))  # one row per run: the first published
    df = df[(df["preset"] == "medium") & (df["delay"] == "20") & df["deterministic"] & df["method"].isin(METHODS)]
    rows, seconds = [], {}
    for (env, options), group in df.groupby(["env", "options"], sort=True):
        settings = {k: v for k, v in json.loads(options).items() if k != "plan_cost"}
        if "plan_cost" in json.loads(options):
            continue  # r^p changes what a learned policy is paid, not what a scripted one does
        t0 = time.monotonic()
        screened = run_standins(list(METHODS), env, settings, 20, episodes)
        seconds[(env, options)] = time.monotonic() - t0
        for method in METHODS:
            learned = group[group["method"] == method]
            if learned.empty:
                continue
            s = screened[method]
            ls, lc, lp = (100 * learned["success_rate"].mean(), 100 * learned["collision_rate"].mean(),
                          learned["plans_per_episode"].mean())
            rows.append([env, options, method, str(len(learned)), f"{ls:.1f} / {lc:.1f} / {lp:.2f}",
                         f"{100 * s['success']:.1f} / {100 * s['collision']:.1f} / {s['plans']:.2f}",
                         f"{100 * s['success'] - ls:+.1f} / {100 * s['collision'] - lc:+.1f} / {s['plans'] - lp:+.2f}"])
    header = ["world", "options", "method", "learned seeds", "learned: success / collision % / plans",
              "stand-in", "stand-in − learned"]
    footer = (f"Stand-ins on {episodes} protocol episodes per world at δ = 20 (`rtmr.analysis.screen`); learned: the "
              "mean over the medium preset's seeds in docs/results/runs.csv (Table 3's evaluation, 2048 "
              "episodes). Screen time per world (3 stand-ins, one compile): "
              + ", ".join(f"{t:.0f} s" for t in seconds.values()) + ".")
    return markdown(header, rows, [False, False, False, True, True, True, True], footer=footer)


if __name__ == "__main__":
    print(main(int(sys.argv[1]) if len(sys.argv) > 1 else 1024), end="")
