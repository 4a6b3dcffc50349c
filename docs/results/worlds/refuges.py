"""Where do trained Freezes wait? The share of their requests and waiting steps made out of every
robot's way (#31; README.md, "The lane probe", where it is read).

    python docs/results/worlds/refuges.py ANALYSIS [ANALYSIS ...] [--out docs/results/worlds/refuges.md]

Each ANALYSIS is an ``rtmr analyze`` output folder (its ``summary.json`` and ``steps-<label>.csv.gz``).
For each analysed Warehouse run, the world it was trained on is built again from its config, and
every recorded step's agent position is looked up in ``rtmr.envs.warehouse.layout.out_of_the_way``
(the agent centres no robot can ever touch: more than 3 units, Chebyshev, from every lane; none on
the open floor). Reported: that share over the requests, over the steps with a plan in progress
(w > 0: a Freeze stands still on them), over all steps and over the time-outs' last 50 steps,
beside the episodes that end in a collision while a plan is in progress. Writes a markdown page
and prints it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def refuges_of(env) -> np.ndarray:
    """[H + 1, W + 1] bool out-of-the-way agent centres of the real-time ``env``'s Warehouse world
    (``layout.out_of_the_way``); SystemExit for a world without a floor."""
    from rtmr.envs.warehouse import layout

    floor = getattr(env.env, "floor", None)
    if floor is None:
        raise SystemExit(f"{type(env.env).__name__} is not a Warehouse world: it has no floor to say where the"
                         " robots cannot reach")
    return layout.out_of_the_way(floor)


def refuge_map(run: str) -> np.ndarray:
    """``refuges_of`` the world the run folder ``run`` trained on."""
    from rtmr.train.policy import load_config, make_env

    return refuges_of(make_env(load_config(run))[0])


def shares(records, refuge: np.ndarray) -> dict[str, float]:
    """The share of each kind of step of ``records`` (an ``rtmr.analysis.records.Behaviour``) whose
    agent position is a refuge (NaN where no step is of that kind)."""
    from rtmr.analysis.records import last_steps

    steps = records.steps
    y = np.clip(np.rint(steps["agent_y"]).astype(int), 0, refuge.shape[0] - 1)
    x = np.clip(np.rint(steps["agent_x"]).astype(int), 0, refuge.shape[1] - 1)
    safe = refuge[y, x]
    kinds = {"requests": steps["request"] > 0, "waiting": steps["wait"] > 0, "all": np.ones(len(safe), bool),
             "timeout_last_50": last_steps(records)}
    return {k: float(safe[m].mean()) if m.any() else float("nan") for k, m in kinds.items()}


def measure(folder: Path) -> list[dict]:
    from rtmr.analysis.records import Behaviour, read_table

    summaries = json.loads((folder / "summary.json").read_text())
    out = []
    for s in summaries:
        tables = (read_table(folder / f"{kind}-{s['label']}.csv.gz") for kind in ("steps", "episodes"))
        records = Behaviour(s, *tables)
        out.append({"analysis": str(folder), "run": s["run"], "method": s["method"], "label": s["label"],
                    "collision": 100 * s["collision_rate"],
                    "collision_waiting": 100 * s["collision_while_waiting_rate"],
                    "timeout": 100 * s["timeout_rate"], **shares(records, refuge_map(s["run"]))})
    return out


def page(results: list[dict], command: str) -> str:
    from rtmr.provenance import machine, today

    lines = ["# Where do trained Freezes wait?", "",
             f"Made by `{command}` ({machine()}, {today()}) from `rtmr analyze` records (Table 3's evaluation as each"
             " analysis ran it). *Out of the way*: an agent position no robot can ever touch"
             " (`rtmr.envs.warehouse.layout.out_of_the_way`: more than 3 units, Chebyshev, from every lane; the open"
             " floor, `robot_routes=floor`, has none, so its runs read 0 % by construction). Read in"
             " [README.md](README.md), \"The lane probe\" (a measurement made after that probe, not a rule's).",
             "",
             "| run | method | collisions (while waiting) | time-outs | requests out of the way | waiting steps out of"
             " the way | all steps out of the way | time-outs' last 50 steps out of the way |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    pct = lambda v: "–" if np.isnan(v) else f"{100 * v:.1f} %"  # noqa: E731
    for r in results:
        lines.append(f"| `{r['run']}` | {r['method']} | {r['collision']:.1f} ({r['collision_waiting']:.1f}) % |"
                     f" {r['timeout']:.1f} % | {pct(r['requests'])} | {pct(r['waiting'])} | {pct(r['all'])} |"
                     f" {pct(r['timeout_last_50'])} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("analyses", nargs="+", help="rtmr analyze output folders")
    ap.add_argument("--out", default=None, help="the page (default: refuges.md beside this script)")
    args = ap.parse_args(argv)
    results = [r for folder in args.analyses for r in measure(Path(folder))]
    out = Path(args.out or HERE / "refuges.md")
    command = "python docs/results/worlds/refuges.py " + " ".join(args.analyses)
    command += f" --out {args.out}" if args.out else ""
    out.write_text(page(results, command))
    out.with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(out.read_text())


if __name__ == "__main__":
    main()
