"""A* with its measured delay against the BFS (#33 item 5): the protocol is README.md's, written
before any run.

    python docs/results/planners/astar.py            # measures D once, trains (resumable), evaluates
    python docs/results/planners/astar.py --render   # latency.md and the figure from what is there

D is measured once on this machine and kept in latency.json (a later run reuses it, so the
training is the same on any machine); runs go to results/planners/{astar,bfs}/ (rtmr reproduce,
resumable). The comparison page is `rtmr compare` over the published rows (docs/results/pages.py).
"""

from __future__ import annotations

import json
import pathlib
import subprocess

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("results/planners")
ENV = "Warehouse-v2"
ASTAR = "examples.astar:planner"
PLANNERS = {"astar": ASTAR, "bfs": "bfs"}
#: One step is the median A* latency over this, so D's median is about the paper's final δ.
TARGET_MEDIAN_DELAY = 20
STATES, BINS, SEED = 256, 8, 0


def measure_d() -> dict:
    """Time A* on sampled states (nothing else should run), apply README.md's step rule, keep it."""
    import numpy as np

    import rtmr
    from rtmr.analysis.latency import delays_of, distribution, measure, sample_states
    from rtmr.provenance import machine

    path = HERE / "latency.json"
    if path.exists():
        return json.loads(path.read_text())
    env, params = rtmr.make(ENV, planner=ASTAR)
    cost = measure(env, params, sample_states(env, params, STATES, SEED), "clock")
    step_ms = round(float(np.median(cost)) / TARGET_MEDIAN_DELAY, 1)
    delays = delays_of(cost, step_ms)
    result = {"env": ENV, "planner": ASTAR, "states": STATES, "seed": SEED, "machine": machine(),
              "ms": [round(float(c), 4) for c in cost], "step_ms": step_ms, "delays": delays.tolist(),
              "delay": distribution(delays, BINS)}
    path.write_text(json.dumps(result, indent=1) + "\n")
    return result


def train(d: str, flags: list[str]) -> None:
    stages = ["2:500000", "10:150000", f"{d}:350000"]
    for name, planner in PLANNERS.items():
        subprocess.run(["rtmr", "reproduce", "--env", ENV, "--preset", "quick", "--methods", "full", "--seeds", "3",
                        "--planner", planner, "--delay", d, "--out", str(OUT / name), "--stages", *stages, *flags],
                       check=True)


def plan_agreement(states: int = 128) -> str:
    """A* against the BFS on the same sampled states: identical plans, path lengths, turns."""
    import numpy as np

    import rtmr
    from rtmr.analysis.latency import sample_states

    astar, params = rtmr.make(ENV, planner=ASTAR)
    bfs, _ = rtmr.make(ENV, planner="bfs")

    def shape(env, state):
        plan = env.planner.plan(env.env, state, params.env)
        w = np.asarray(plan.waypoints)[: int(plan.count)]
        length = float(np.abs(np.diff(w, axis=0)).sum()) if len(w) > 1 else 0.0
        d = np.sign(np.diff(w, axis=0))
        return w, length, int(np.sum(np.any(d[1:] != d[:-1], axis=1))) if len(w) > 2 else 0

    same, lengths, turns = 0, [], []
    for state in sample_states(astar, params, states, SEED):
        (wa, la, ta), (wb, lb, tb) = shape(astar, state), shape(bfs, state)
        same += int(wa.shape == wb.shape and np.allclose(wa, wb))
        lengths.append((la, lb))
        turns.append((ta, tb))
    lengths, turns = np.array(lengths), np.array(turns)
    lines = ["| on the same sampled states | A* | BFS |", "|---|---:|---:|",
             f"| identical plans | {same} of {states} | |",
             f"| path length, units: median / mean | {np.median(lengths[:, 0]):.1f} / {lengths[:, 0].mean():.2f} | "
             f"{np.median(lengths[:, 1]):.1f} / {lengths[:, 1].mean():.2f} |",
             f"| plans of unequal length | {int(np.sum(lengths[:, 0] != lengths[:, 1]))} | |",
             f"| turns a plan, mean | {turns[:, 0].mean():.2f} | {turns[:, 1].mean():.2f} |", "",
             f"{ENV}, {states} states sampled as `rtmr latency` samples them (seed {SEED}). "
             "`python docs/results/planners/astar.py --render`."]
    return "\n".join(lines) + "\n"


def render(result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    ms = np.array(result["ms"])
    lines = [
        "| | value |", "|---|---:|",
        f"| sampled states | {result['states']} (seed {result['seed']}) |",
        f"| A* latency, median / 90th percentile / max | {np.median(ms):.2f} / {np.percentile(ms, 90):.2f} / "
        f"{ms.max():.2f} ms |",
        f"| one step (median / {TARGET_MEDIAN_DELAY}) | {result['step_ms']:g} ms |",
        f"| D | `{result['delay']}` |",
        "",
        f"{result['env']}, `--planner {result['planner']}`, wall-clock latency (the fastest of 3 runs a state), "
        f"measured on {result['machine']}. `python docs/results/planners/astar.py`.",
    ]
    (HERE / "latency.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist(result["delays"], bins=range(1, max(result["delays"]) + 2), color="#4a7ab5")
    ax.set_xlabel(f"δ = ⌈latency / {result['step_ms']:g} ms⌉")
    ax.set_ylabel("sampled states")
    ax.set_title("A* on Warehouse-v2: its delay distribution", fontsize=9)
    fig.tight_layout()
    fig.savefig(HERE / "latency.png", dpi=120)
    print((HERE / "latency.md").read_text(), end="")
    (HERE / "plans.md").write_text(plan_agreement())
    print((HERE / "plans.md").read_text(), end="")


def main() -> None:
    from rtmr.results.study import run_study

    run_study(__doc__, lambda flags: train(measure_d()["delay"], flags), lambda: render(measure_d()))


if __name__ == "__main__":
    main()
