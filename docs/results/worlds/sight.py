"""Does the stand-in see more than the learner? (#31; the rule in README.md, "Does the stand-in see
more than the learner?", written before this ran.)

    python docs/results/worlds/sight.py [--episodes 1024] [--render]

The learned runs are the rows of ``docs/results/runs.csv`` that the rule names: the paper preset,
Warehouse-v1 (the R_e without the collision refund), worlds 3 and 1 of the aisle shortlist (the
runs finished when the rule was applied; ``WORLDS``), Freeze, Avoid or Fixed (20), seed 0, Table
3's evaluation at δ = 20. Each is set beside its method's stand-in on
the same world and the protocol's episodes (``rtmr.analysis.screen.run_standins``), once with the
dodge reading every obstacle from the state (the screens published so far) and once reading only
what the image shows (``sight="view"``). Writes ``sight.json`` (the stand-ins' metrics, per
world and sight) and ``sight.md`` (each run beside both, the mean absolute differences and the
rule's verdict); ``--render`` rewrites the page from the JSON and runs.csv alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rtmr.agents.standins import SIGHTS  # the page's two stand-in columns, in order

HERE = Path(__file__).resolve().parent
RUNS = HERE.parent / "runs.csv"
METHODS = ("freeze", "avoid", "fixed-clock-20")
DELAY = 20
#: The rule's worlds, as runs.csv writes their options: world 3, then world 1.
WORLDS = ('{"aisle_width": 12, "robot_routes": "floor", "view_size": 4}',
          '{"aisle_width": 12, "obstacle_clearance": 8, "robot_routes": "floor", "view_size": 4}')


def learned_rows(runs: Path = RUNS):
    """The rule's learned runs: a DataFrame of runs.csv rows (one per run, the first published:
    ``rtmr.results.select.earliest``), in the order they were published."""
    from rtmr.results.select import earliest, load

    df = earliest(load([str(runs)]))
    keep = ((df["env"] == "Warehouse-v1") & (df["preset"] == "paper") & df["options"].isin(WORLDS) & df["method"].isin(METHODS)
            & (df["seed"] == 0) & (df["delay"] == str(DELAY)) & df["deterministic"])
    return df[keep].reset_index(drop=True)


def measure(rows, episodes: int, saved: dict) -> dict:
    """Each world's stand-ins of the rows' methods under both sights, into ``saved`` (resuming)."""
    from rtmr.analysis.screen import run_standins

    for options in dict.fromkeys(rows["options"]):
        methods = [m for m in METHODS if m in set(rows[rows["options"] == options]["method"])]
        world = saved["worlds"].setdefault(options, {})
        for sight in SIGHTS:
            if all(m in world.get(sight, {}) for m in methods):
                continue
            world[sight] = run_standins(methods, "Warehouse-v1", json.loads(options), DELAY, episodes, sight=sight)
            print(f"{options} sight={sight}: done", flush=True)
    return saved


def differences(rows, saved: dict) -> dict[str, float]:
    """Per sight, the mean absolute difference in points between stand-in and learned success and
    collision rates, over every row (two numbers a row)."""
    out = {}
    for sight in SIGHTS:
        gaps = []
        for _, r in rows.iterrows():
            s = saved["worlds"][r["options"]][sight][r["method"]]
            gaps += [abs(100 * (s["success"] - r["success_rate"])), abs(100 * (s["collision"] - r["collision_rate"]))]
        out[sight] = sum(gaps) / len(gaps)
    return out


def render(rows, saved: dict) -> str:
    from rtmr.results.report import markdown
    from rtmr.train.methods import method_label

    table = []
    for _, r in rows.iterrows():
        world = saved["worlds"][r["options"]]
        cells = [" ".join(f"{k}={v}" for k, v in json.loads(r["options"]).items()), method_label(r["method"]),
                 f"{100 * r['success_rate']:.1f} / {100 * r['collision_rate']:.1f} / {100 * r['timeout_rate']:.1f}"]
        for sight in SIGHTS:
            s = world[sight][r["method"]]
            cells.append(f"{100 * s['success']:.1f} / {100 * s['collision']:.1f} / {100 * s['timeout']:.1f} "
                         f"({100 * (s['success'] - r['success_rate']):+.1f}, {100 * (s['collision'] - r['collision_rate']):+.1f})")
        table.append(cells)
    gap = differences(rows, saved)
    adopted = gap["view"] < gap["state"]
    intro = (f"Made by `python docs/results/worlds/sight.py --episodes {saved['episodes']}` from "
             f"[../runs.csv](../runs.csv)'s rows named by the rule ([README.md](README.md), \"Does the stand-in "
             f"see more than the learner?\", written before it ran): the paper preset, seed 0, Table 3's "
             f"evaluation at δ = {DELAY} (2048 episodes); each stand-in on {saved['episodes']} protocol episodes "
             "of the same world. Rates are success / collisions / time-outs in %; in brackets, stand-in − learned "
             "success and collisions in points.")
    verdict = (f"Mean absolute difference over the {len(rows)} runs' success and collision rates: "
               f"{gap['state']:.1f} points with the dodge reading the state, {gap['view']:.1f} reading the view. "
               + ("By the rule, the view-limited dodge becomes the screen's default."
                  if adopted else "By the rule, the screen keeps the dodge that reads the state."))
    page = markdown(["world (all paper preset, Warehouse-v1)", "method", "learned", "stand-in, dodge reads the state",
                     "stand-in, dodge reads the view"], table, [False, False, True, True, True], intro=intro)
    return page + "\n" + verdict + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=1024)
    parser.add_argument("--render", action="store_true", help="rewrite the page from sight.json and runs.csv")
    args = parser.parse_args()
    rows = learned_rows()
    if rows.empty:
        raise SystemExit(f"{RUNS} has no row the rule names (paper preset, Warehouse-v1, worlds 3 and 1)")
    path = HERE / "sight.json"
    saved = json.loads(path.read_text()) if path.exists() else {"episodes": args.episodes, "worlds": {}}
    if not args.render:
        if saved["episodes"] != args.episodes:
            raise SystemExit(f"{path} holds stand-ins on {saved['episodes']} episodes; move it away first")
        saved = measure(rows, args.episodes, saved)
        path.write_text(json.dumps(saved, indent=1) + "\n")
    (HERE / "sight.md").write_text(render(rows, saved))
    print((HERE / "sight.md").read_text(), end="")


if __name__ == "__main__":
    main()
