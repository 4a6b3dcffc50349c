"""The plan bit's initial probability on Glide-v1 (README.md, "A remedy to try", whose rule was
written before any run): Freeze, seeds 0-2, the comparison's preset with
``--initial-plan-probability 0.05``, paired by seed with the default Freeze runs.

    python docs/results/glide/initial_plan.py [--ray]   # trains (resumable), evaluates, judges
    python docs/results/glide/initial_plan.py --render  # publishes the rows and judges them

Runs go to results/glide/initial-plan/; the rows to docs/results/runs.csv; the paired page
(initial_plan/) through docs/results/pages.py.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from compare import ENV, EVALUATION, PRESET, SEEDS  # noqa: E402  (the comparison's preset, one place)

OUT = pathlib.Path("results/glide/initial-plan")
#: 1/δ* for the final δ* = 20 (README.md says why this one value).
PROBABILITY = 0.05
METHOD = "freeze"
#: The rule's parts: every seed's plans an episode at least this, and the seeds' mean time-outs at most this.
MIN_PLANS, MAX_TIMEOUTS = 1.0, 0.05


def train_and_evaluate(flags: list[str]) -> None:
    subprocess.run(["rtmr", "reproduce", "--env", ENV, "--preset", PRESET, "--seeds", str(SEEDS), *EVALUATION,
                    "--methods", METHOD, "--initial-plan-probability", str(PROBABILITY), "--out", str(OUT), *flags],
                   check=True)


def verdict(path: str) -> str:
    """The rule applied to the results table ``path``: each seed's plans and time-outs, and whether
    the variant holds the plan bit (both parts), beside the default runs of the same seeds."""
    from rtmr.results.select import earliest, load

    df = earliest(load([path]))
    df = df[(df["env"] == ENV) & (df["preset"] == PRESET) & (df["method"] == METHOD) & df["deterministic"]
            & (df["episodes"] == 2048) & (df["delay"] == "20") & (df["options"] == "{}")]
    probability = df["training"].map(lambda t: json.loads(t).get("network.initial_plan_probability"))
    variant = {int(r["seed"]): r for r in df[probability == PROBABILITY].to_dict("records")}
    default = {int(r["seed"]): r for r in df[probability.isna()].to_dict("records")}
    if len(variant) < SEEDS:
        return f"{len(variant)} of {SEEDS} seeds of the variant evaluated: no verdict yet"
    lines = ["seed | default: plans, time-outs | variant: plans, time-outs"]
    for seed in sorted(variant):
        d, v = default.get(seed), variant[seed]
        old = f"{d['plans_per_episode']:.2f}, {100 * d['timeout_rate']:.1f} %" if d else "-"
        lines.append(f"{seed} | {old} | {v['plans_per_episode']:.2f}, {100 * v['timeout_rate']:.1f} %")
    part1 = all(v["plans_per_episode"] >= MIN_PLANS for v in variant.values())
    timeouts = sum(v["timeout_rate"] for v in variant.values()) / len(variant)
    part2 = timeouts <= MAX_TIMEOUTS
    lines.append(f"part 1 (every seed >= {MIN_PLANS} plans): {'holds' if part1 else 'fails'}; "
                 f"part 2 (mean time-outs {100 * timeouts:.1f} % <= {100 * MAX_TIMEOUTS:.0f} %): {'holds' if part2 else 'fails'}")
    lines.append(f"the variant {'holds' if part1 and part2 else 'does not hold'} the plan bit")
    return "\n".join(lines)


def render() -> None:
    from rtmr.results.study import RUNS, publish

    if (OUT / "runs.csv").exists():
        print(f"published {publish([str(OUT)])} new rows to {RUNS}")
    print(verdict(RUNS))


def main() -> None:
    from rtmr.results.study import run_study

    run_study(__doc__, train_and_evaluate, render)


if __name__ == "__main__":
    main()
