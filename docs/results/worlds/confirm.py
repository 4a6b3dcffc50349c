"""Confirm a shortlisted world by training (#31 item 4), with the training criterion written in
README.md ("The grid screen and its criterion") before any grid world ran.

    python docs/results/worlds/confirm.py ENV OUT --options NAME=VALUE ... [--preset P]
        [--order METHOD METHOD METHOD] [rtmr train flags]

Runs, one at a time (``rtmr reproduce`` at the medium preset unless ``--preset`` names another,
resuming whatever OUT holds): seed 0
of Freeze, then Avoid, then Fixed (20) (``--order`` names another order of the three: it changes
what a failing world costs, never its verdict); a part that fails on seed 0 by more than 1 point
ends the world there (the W7 rule); otherwise seeds 1-2 of all three, and the 3-seed means decide. Prints
each decision; the runs stay in OUT (their rows in OUT/<env>/runs.csv) for the results table.
Any other flag goes to every run (``--initial-plan-probability 0.05``: a change of training, judged
by the same criterion).
"""

from __future__ import annotations

import argparse
import subprocess
import sys

METHODS = ("freeze", "avoid", "fixed-clock-20")
MARGIN = 1.0  # points: a seed-0 failure closer than this goes on to three seeds


def parts(means: dict[str, dict[str, float]]) -> dict[str, tuple[bool, float]]:
    """Each part of the training criterion as (holds, by how many points it fails: 0 if it holds),
    from the methods' mean rates in percent; a part whose methods have not run is left out."""
    out = {}
    f, a, x = (means.get(m) for m in METHODS)
    if f:
        short = max(20.0 - f["collision"], f["success"] - 80.0, 0.0)
        out["1 Freeze collides >= 20 %, succeeds <= 80 %"] = (short == 0.0, short)
    if f and a:
        short = max(a["collision"] - f["collision"], 0.0)
        out["2 Avoid collides no more than Freeze"] = (short == 0.0, short)
    if x:
        short = max(80.0 - x["success"], x["success"] - 95.0, 0.0)
        out["3 Fixed (20) succeeds in 80-95 %"] = (short == 0.0, short)
    for m, r in zip(METHODS, (f, a, x)):
        if r:
            short = max(r["timeout"] - 5.0, 0.0)
            out[f"4 {m} times out <= 5 %"] = (short == 0.0, short)
    return out


def means(out: str, seeds: tuple[int, ...]) -> dict[str, dict[str, float]]:
    from rtmr.results.select import load

    try:
        df = load([out])
    except Exception:  # nothing evaluated yet
        return {}
    df = df[df["deterministic"] & (df["delay"] == "20") & df["seed"].isin(seeds)]
    got = {}
    for m in METHODS:
        rows = df[df["method"] == m]
        if len(set(rows["seed"])) == len(seeds):
            got[m] = {"success": 100 * rows["success_rate"].mean(), "collision": 100 * rows["collision_rate"].mean(),
                      "timeout": 100 * rows["timeout_rate"].mean(), "plans": rows["plans_per_episode"].mean()}
    return got


def train(env: str, out: str, options: list[str], method: str, seeds: int, flags: list[str] = (),
          preset: str = "medium") -> None:
    command = ["rtmr", "reproduce", "--env", env, "--preset", preset, "--methods", method, "--seeds", str(seeds),
               "--out", out, *flags, "--options", *options]
    print("$", " ".join(command), flush=True)
    subprocess.run(command, check=True)


def report(label: str, got: dict[str, dict[str, float]]) -> dict[str, tuple[bool, float]]:
    for m, r in got.items():
        print(f"  {label} {m}: success {r['success']:.1f} %, collision {r['collision']:.1f} %, "
              f"time-out {r['timeout']:.1f} %, plans {r['plans']:.2f}", flush=True)
    judged = parts(got)
    for name, (ok, short) in judged.items():
        print(f"  part {name}: {'holds' if ok else f'fails by {short:.1f} points'}", flush=True)
    return judged


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("env")
    parser.add_argument("out")
    parser.add_argument("--options", nargs="*", default=[])
    parser.add_argument("--preset", default="medium", help="the criterion's preset is medium; paper is choice (a)")
    parser.add_argument("--order", nargs=3, default=list(METHODS), metavar="METHOD",
                        help=f"the order of seed 0's runs, a permutation of {' '.join(METHODS)}")
    args, flags = parser.parse_known_args()
    if sorted(args.order) != sorted(METHODS):
        parser.error(f"--order must name each of {', '.join(METHODS)} once, not {' '.join(args.order)}")
    for method in args.order:  # seed 0, stopping at a clear failure
        train(args.env, args.out, args.options, method, 1, flags, args.preset)
        judged = report("seed 0", means(args.out, (0,)))
        clear = [n for n, (ok, short) in judged.items() if not ok and short > MARGIN]
        if clear:
            print(f"world fails on seed 0: {'; '.join(clear)}", flush=True)
            return 1
    for method in args.order:
        train(args.env, args.out, args.options, method, 3, flags, args.preset)
    judged = report("seeds 0-2", means(args.out, (0, 1, 2)))
    failed = [n for n, (ok, _) in judged.items() if not ok]
    print("world passes" if not failed else f"world fails on 3 seeds: {'; '.join(failed)}", flush=True)
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
