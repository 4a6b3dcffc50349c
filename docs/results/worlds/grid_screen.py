"""The grid screen of #31 item 3: every world of the grid written in README.md ("The grid screen and
its criterion"; Glide's in ../glide/README.md), measured by scripted stand-ins, judged by the
shortlist rule written there before any of them ran, and ordered for training.

    python docs/results/worlds/grid_screen.py warehouse   # or any family of GRIDS; [--episodes 1024]

Writes ``grid/<env>.json`` (every world's stand-in metrics; saved after each compiled group, so an
interrupted screen resumes where it stopped) and ``grid/<env>.md`` (every candidate, each part of
the rule, the shortlist in training order). ``--render`` rewrites the page from the JSON alone.
"""

from __future__ import annotations

import argparse
import itertools
import json
import pathlib
import time

HERE = pathlib.Path(__file__).parent / "grid"
STANDINS = ["freeze", "avoid", "fixed-clock-20", "no-obstacles"]
DELAY = 20

#: The grid, as written before the screen.
GRIDS = {
    "warehouse": ("Warehouse-v2", {"view_size": [8, 10, 12, 16, 24], "robot_routes": ["lanes", "floor"],
                                   "obstacle_clearance": [16.0, 8.0], "start_distance": [48.0, 96.0]}),
    "evade": ("Evade-v2", {"view_size": [8, 10, 12, 16, 24], "obstacle_clearance": [16.0, 12.0, 8.0],
                           "start_distance": [48.0, 96.0]}),
    # written in ../glide/README.md, before the screen
    "glide": ("Glide-v0", {"view_size": [32, 16], "num_obstacles": [10, 16, 20], "obstacle_clearance": [16.0, 8.0]}),
    # README.md, "If G8b fails too: a paper-scale grid screen", written before G8b's result
    "warehouse-paper": ("Warehouse-v2", {"view_size": [4, 6, 8], "robot_routes": ["floor"],
                                         "obstacle_clearance": [16.0, 8.0], "start_distance": [48.0, 96.0]}),
    # README.md, "Denser floors", written before the option existed
    "warehouse-aisles": ("Warehouse-v2", {"aisle_width": [12, 8], "view_size": [4, 6, 8], "robot_routes": ["floor"],
                                          "obstacle_clearance": [16.0, 8.0], "start_distance": [48.0, 96.0]}),
    # README.md, "If world 5 fails", written before world 5's result and before this screen
    "warehouse-lanes": ("Warehouse-v2", {"aisle_width": [16, 12], "view_size": [4], "robot_routes": ["lanes"],
                                         "obstacle_clearance": [16.0, 8.0], "start_distance": [48.0, 96.0]}),
}

#: Where each family's rule is written, when not in README.md's "The grid screen and its criterion".
RULE_PAGES = {"glide": "../glide/README.md", "warehouse-paper": "README.md, \"If G8b fails too\"",
              "warehouse-aisles": "README.md, \"Denser floors\"", "warehouse-lanes": "README.md, \"If world 5 fails\""}

#: Stand-ins screened beside the judged ones, per family (shown, never judged).
SHOWN = {"warehouse-paper": ["safe-freeze"], "warehouse-aisles": ["safe-freeze"], "warehouse-lanes": ["safe-freeze"]}


def standins(family: str) -> list[str]:
    return [STANDINS[0], *SHOWN.get(family, []), *STANDINS[1:]]

#: The shortlist rule (README.md), in percent and plans: each training threshold moved by the
#: stand-in's measured bias; and the mean biases that order the shortlist.
RULES = {
    "warehouse": {"min_plans": 2.0, "freeze_collision": 20.4, "freeze_success": 77.7, "avoid_minus_freeze": 2.2,
                  "fixed_success": (77.3, 98.9), "timeout": 10.0,
                  "anchor": {"freeze_collision": (2.3, 32.0), "fixed_success": (0.6, 90.3)}},
    "evade": {"min_plans": 2.0, "freeze_collision": 29.6, "freeze_success": 71.1, "avoid_minus_freeze": -4.7,
              "fixed_success": (74.7, 95.7), "timeout": 10.0,
              "anchor": {"freeze_collision": (12.2, 25.6), "fixed_success": (-2.3, 89.6)}},
    # The Freeze thresholds moved by the Freeze stand-in's bias at the paper's scale (stand-in − the
    # paper-scale Freeze of seed 0, points; README.md, "If G8b fails too"): collisions +9.77 (G8),
    # +10.79 (G8b); success -5.18, -6.20. Avoid's and Fixed (20)'s medium biases, as in "warehouse".
    "warehouse-paper": {"min_plans": 2.0, "freeze_collision": 29.8, "freeze_success": 74.8,
                        "avoid_minus_freeze": -7.2, "fixed_success": (77.3, 98.9), "timeout": 10.0,
                        "anchor": {"freeze_collision": (10.3, 32.0), "fixed_success": (0.6, 90.3)}},
    # no trained Glide run measures a bias: the training criterion's thresholds as they are
    "glide": {"min_plans": 2.0, "freeze_collision": 20.0, "freeze_success": 80.0, "avoid_minus_freeze": 0.0,
              "fixed_success": (80.0, 95.0), "timeout": 10.0,
              "anchor": {"freeze_collision": (0.0, 32.0), "fixed_success": (0.0, 90.3)}},
}


RULES["warehouse-aisles"] = RULES["warehouse-paper"]  # README.md, "Denser floors": the paper-scale rule unchanged
# README.md, "If world 5 fails": every threshold moved by its method's 4-pixel bias (learned − stand-in,
# points) of the paper-scale runs with Warehouse-v1's R_e (world 3's three, world 1's Fixed (20)): Freeze
# success -14.94, collisions +15.92, time-outs -0.97; Avoid collisions +18.99, time-outs -5.67; Fixed (20)
# success -16.70 and -16.01 (mean -16.36), time-outs -1.81 and -1.27 (mean -1.54). Time-outs per method.
RULES["warehouse-lanes"] = {"min_plans": 2.0, "freeze_collision": 4.1, "freeze_success": 94.9,
                            "avoid_minus_freeze": -3.1, "fixed_success": (96.4, 111.4),
                            "timeout": {"freeze": 6.0, "avoid": 10.7, "fixed-clock-20": 6.5},
                            "anchor": {"freeze_collision": (-15.9, 32.0), "fixed_success": (16.4, 90.3)}}


def cells(family: str) -> list[dict]:
    axes = GRIDS[family][1]
    return [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())]


def key(cell: dict) -> str:
    return json.dumps(cell, sort_keys=True)


def screen(family: str, episodes: int) -> dict:
    """Every world's stand-ins, resuming from ``grid/<family>.json``."""
    from rtmr.analysis.screen import run_worlds, static_key

    env = GRIDS[family][0]
    path = HERE / f"{family}.json"
    saved = json.loads(path.read_text()) if path.exists() else {"env": env, "delay": DELAY, "episodes": episodes, "worlds": {}}
    if saved["episodes"] != episodes or saved["env"] != env:
        raise SystemExit(f"{path} holds a screen of {saved['env']} on {saved['episodes']} episodes; move it away first")
    todo = [c for c in cells(family) if key(c) not in saved["worlds"]]
    groups: dict[str, list[dict]] = {}
    for c in todo:
        groups.setdefault(static_key(env, c), []).append(c)
    for members in groups.values():
        t0 = time.monotonic()
        got = run_worlds([(c, standins(family)) for c in members], env, DELAY, episodes)
        for c, r in zip(members, got):
            saved["worlds"][key(c)] = r
        HERE.mkdir(exist_ok=True)
        path.write_text(json.dumps(saved, indent=1) + "\n")
        print(f"{len(saved['worlds'])}/{len(cells(family))} worlds, {time.monotonic() - t0:.0f} s for {len(members)}", flush=True)
    return saved


def judge(family: str, r: dict) -> dict:
    """Each part of the shortlist rule for one world's stand-ins ``r`` (fractions)."""
    rule = RULES[family]
    fc, fs = 100 * r["freeze"]["collision"], 100 * r["freeze"]["success"]
    ac, xs = 100 * r["avoid"]["collision"], 100 * r["fixed-clock-20"]["success"]
    lo, hi = rule["fixed_success"]
    judged = ("freeze", "avoid", "fixed-clock-20")
    worst_timeout = max(100 * r[m]["timeout"] for m in judged)
    limit = rule["timeout"] if isinstance(rule["timeout"], dict) else dict.fromkeys(judged, rule["timeout"])
    parts = {
        "S1": r["no-obstacles"]["plans"] >= rule["min_plans"],
        "S2": fc >= rule["freeze_collision"] and fs <= rule["freeze_success"],
        "S3": ac - fc <= rule["avoid_minus_freeze"],
        "S4": lo <= xs <= hi,
        "S5": all(100 * r[m]["timeout"] <= limit[m] for m in judged),
    }
    (bc, pc), (bx, px) = rule["anchor"]["freeze_collision"], rule["anchor"]["fixed_success"]
    distance = abs(fc - bc - pc) + abs(xs - bx - px)
    return {"parts": parts, "shortlisted": all(parts.values()), "distance": distance, "worst_timeout": worst_timeout}


def render(family: str, saved: dict) -> str:
    from rtmr.analysis.screen import LABELS
    from rtmr.results.report import markdown

    env = saved["env"]
    rows, short = [], []
    for c in cells(family):
        r = saved["worlds"].get(key(c))
        if r is None:
            continue
        j = judge(family, r)
        options = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in c.items())
        f, a, x = r["freeze"], r["avoid"], r["fixed-clock-20"]
        models = [f, *(r[m] for m in SHOWN.get(family, []))]
        rows.append([options, f"{r['no-obstacles']['plans']:.2f}",
                     *(f"{100 * m['success']:.1f} / {100 * m['collision']:.1f} ({100 * m['collision_waiting']:.1f}) / "
                       f"{m['plans']:.2f}" for m in models),
                     f"{100 * a['success']:.1f} / {100 * a['collision']:.1f} / {a['plans']:.2f}",
                     f"{100 * x['success']:.1f} / {100 * x['collision']:.1f} / {x['plans']:.2f}",
                     f"{j['worst_timeout']:.1f}", " ".join(p if ok else f"~~{p}~~" for p, ok in j["parts"].items()),
                     f"{j['distance']:.1f}" if j["shortlisted"] else ""])
        if j["shortlisted"]:
            short.append((j["distance"], -c["view_size"], options))
    freeze = ["Freeze: success / collision (while waiting) % / plans",
              *(f"{LABELS[m]} (shown, not judged)" for m in SHOWN.get(family, []))]
    header = ["world", "fewest plans (no obstacles)", *freeze,
              "Avoid", "Fixed (20)", "worst time-out %", "parts (struck: fails)", "distance"]
    intro = (f"{env}, δ = {saved['delay']}, {saved['episodes']} protocol episodes per stand-in, no training "
             f"(`python docs/results/worlds/grid_screen.py {family}`); the rule and the order: "
             + RULE_PAGES.get(family, "README.md, \"The grid screen and its criterion\"")
             + ". Shortlist in training order: "
             + ("; ".join(f"{i + 1}. `{o}` ({d:.1f})" for i, (d, _, o) in enumerate(sorted(short))) or "none") + ".")
    return markdown(header, rows, [False] + [True] * (4 + len(freeze)) + [False, True], intro=intro)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("family", choices=sorted(GRIDS))
    parser.add_argument("--episodes", type=int, default=1024)
    parser.add_argument("--render", action="store_true", help="rewrite the page from the saved JSON only")
    args = parser.parse_args()
    if args.render:
        saved = json.loads((HERE / f"{args.family}.json").read_text())
    else:
        saved = screen(args.family, args.episodes)
    (HERE / f"{args.family}.md").write_text(render(args.family, saved))
    print((HERE / f"{args.family}.md").read_text(), end="")


if __name__ == "__main__":
    main()
