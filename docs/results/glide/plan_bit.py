"""Levers against the learned plan bit's collapse on Glide-v1 (README.md: each lever's rule was
written before any run with it): Freeze, seeds 0-2, the comparison's preset with one training
change, paired by seed with the default Freeze runs, judged by the same two parts.

    python docs/results/glide/plan_bit.py LEVER [--ray]   # trains (resumable), evaluates, judges
    python docs/results/glide/plan_bit.py LEVER --render  # publishes the rows and judges them

LEVER: initial-plan (``--initial-plan-probability 0.05``, run 2026-12-21: fails) or entropy
(``--entropy-cost 0.01``, run 2026-12-21: fails). Runs go to results/glide/<lever>/; the rows to docs/results/runs.csv;
the paired page (<lever>_to_default.md) through docs/results/pages.py.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
from typing import NamedTuple

HERE = pathlib.Path(__file__).parent


def _comparison():
    """The Glide comparison's script beside this one, loaded by path under its own name (a bare
    ``import compare`` can find another ``compare`` module first, e.g. bench/compare.py)."""
    from rtmr.results.scripts import load_script

    return load_script(HERE / "compare.py", "glide_compare")


_c = _comparison()
ENV, EVALUATION, PRESET, SEEDS = _c.ENV, _c.EVALUATION, _c.PRESET, _c.SEEDS  # the comparison's preset, one place

METHOD = "freeze"
#: The rule's parts: every seed's plans an episode at least this, and the seeds' mean time-outs at most this.
MIN_PLANS, MAX_TIMEOUTS = 1.0, 0.05


class Lever(NamedTuple):
    flag: str
    """The ``rtmr train`` flag."""
    key: str
    """Its name in a results row's ``training`` (``rtmr.train.presets.beyond_preset``)."""
    value: float


LEVERS = {
    # 1/δ* for the final δ* = 20 (README.md, "A remedy to try").
    "initial-plan": Lever("--initial-plan-probability", "network.initial_plan_probability", 0.05),
    # PureJaxRL's default; Table 3's is 0.0 (README.md, "The next lever").
    "entropy": Lever("--entropy-cost", "ppo.entropy_cost", 0.01),
}


def out(lever: str) -> pathlib.Path:
    return pathlib.Path("results/glide") / lever


def train_and_evaluate(lever: str, flags: list[str]) -> None:
    change = LEVERS[lever]
    subprocess.run(["rtmr", "reproduce", "--env", ENV, "--preset", PRESET, "--seeds", str(SEEDS), *EVALUATION,
                    "--methods", METHOD, change.flag, str(change.value), "--out", str(out(lever)), *flags], check=True)


def verdict(path: str, lever: str) -> str:
    """The rule applied to the results table ``path``: each seed's plans and time-outs, and whether
    the lever holds the plan bit (both parts), beside the default runs of the same seeds."""
    from rtmr.results.select import earliest, load

    change = LEVERS[lever]
    df = earliest(load([path]))
    df = df[(df["env"] == ENV) & (df["preset"] == PRESET) & (df["method"] == METHOD) & df["deterministic"]
            & (df["episodes"] == 2048) & (df["delay"] == "20") & (df["options"] == "{}")]
    extra = df["training"].map(lambda t: {k: v for k, v in json.loads(t).items() if not k.startswith("eval.")})
    variant = {int(r["seed"]): r for r in df[extra.map(lambda e: e == {change.key: change.value})].to_dict("records")}
    default = {int(r["seed"]): r for r in df[extra.map(lambda e: e == {})].to_dict("records")}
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


def render(lever: str) -> None:
    from rtmr.results.study import RUNS, publish

    if (out(lever) / "runs.csv").exists():
        print(f"published {publish([str(out(lever))])} new rows to {RUNS}")
    print(verdict(RUNS, lever))


def main() -> None:
    from rtmr.results.study import run_study

    if len(sys.argv) < 2 or sys.argv[1] not in LEVERS:
        raise SystemExit(f"usage: plan_bit.py LEVER [--ray | --render], LEVER one of {', '.join(LEVERS)}")
    lever = sys.argv[1]
    run_study(__doc__, lambda flags: train_and_evaluate(lever, flags), lambda: render(lever), sys.argv[2:])


if __name__ == "__main__":
    main()
