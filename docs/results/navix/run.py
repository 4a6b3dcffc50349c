"""rtmr's PPO on Navix (#32 item 3): `full` with r^p = 0 and `never` (the planner off) on
Navix-Empty-Random-8x8-v0 and Navix-Dynamic-Obstacles-6x6-Random-v0, 1 M steps, seeds 0-4, at the
preset README.md names; learning curves and final success with 95 % intervals.

    python docs/results/navix/run.py            # trains (resumable), evaluates, writes the page
    python docs/results/navix/run.py --render   # the page and figure from the results only

Needs ``pip install -e ".[navix]"``. Runs go to results/navix/ (``rtmr reproduce``, resumable).
"""

from __future__ import annotations

import pathlib
import subprocess

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("results/navix")
ENVS = ("Navix-Empty-Random-8x8-v0", "Navix-Dynamic-Obstacles-6x6-Random-v0")
#: The preset: quick's PPO, one stage of 1 M steps at δ = 2, r^p = 0, 11 evaluations for the
#: curve, Table 3's final evaluation (deterministic, 2048 episodes) at the δ trained at, 2.
FLAGS = ["--preset", "quick", "--stages", "2:1000000", "--plan-cost", "0", "--num-evals", "11",
         "--deterministic", "--final-episodes", "2048", "--num-eval-envs", "128"]


def train(flags: list[str]) -> None:
    from rtmr.eval.runs import evaluation_path
    from rtmr.sweep.specs import folder_name

    for env in ENVS:
        subprocess.run(["rtmr", "reproduce", "--env", env, "--methods", "full,never", "--seeds", "5",
                        "--episodes", "2048", "--delay", "2", "--out", str(OUT), *FLAGS, *flags], check=True)
        for run in sorted((OUT / folder_name(env)).glob("*/seed*[0-9]")):  # the sampled policy beside it
            if not evaluation_path(run, "2", 2048, False).exists():
                subprocess.run(["rtmr", "evaluate", str(run), "--delay", "2", "--episodes", "2048", "--stochastic"],
                               check=True)


def _cell(values: list[float], digits: int = 1) -> str:
    from rtmr.eval.stats import mean_ci

    e = mean_ci(values)
    return f"{e.mean:.{digits}f} ± {e.half_width:.{digits}f}"


def table(path: str) -> str:
    """The page ``table.md``: rtmr's rows of the results table ``path`` for the two environments,
    and Navix's own PPO from ``navix_ppo.json`` beside them (docs/results/pages.py remakes it)."""
    import json

    import numpy as np

    from rtmr.eval.stats import mean_ci
    from rtmr.registry import family
    from rtmr.results.report import markdown
    from rtmr.results.select import earliest, load

    df = earliest(load([path]))  # one row per run: the first published, where a run was repeated elsewhere
    df = df[(df["preset"] == "quick") & (df["delay"] == "2") & (df["episodes"] == 2048)]
    rows, verdicts = [], []
    for env in ENVS:
        for method in ("never", "full"):
            cell = df[(df["env"] == env) & (df["method"] == method)]
            det, sam = cell[cell["deterministic"]], cell[~cell["deterministic"]]
            if det.empty:
                continue
            rows.append([family(env), method, str(len(det)), _cell(list(100 * det["success_rate"])),
                         _cell(list(100 * sam["success_rate"])) if len(sam) > 1 else "-",
                         _cell(list(100 * det["collision_rate"])), _cell(list(det["plans_per_episode"]), 2)])
            if method == "never":
                e = mean_ci(list(100 * det["success_rate"]))
                ok = e.mean >= 90 and e.mean - e.half_width > 80
                verdicts.append(f"{family(env)}: `never` {e.mean:.1f} ± {e.half_width:.1f} % "
                                f"({'passes' if ok else 'fails'} the rule)")
    footer = ("rtmr's PPO, the quick preset's PPO settings, one stage of 1 M steps at δ = 2, r^p = 0; evaluated at "
              "δ = 2 on 2048 episodes per seed, with the most likely action (Table 3's protocol, the rule's) and "
              "sampled; mean ± 95 % Student-t half-width over seeds. `never`: the plan bit fixed at 0 (plain PPO). "
              "`python docs/results/navix/run.py`.")
    header = ["environment", "method", "seeds", "success % (deterministic)", "success % (sampled)",
              "collisions % (deterministic)", "plans / episode (deterministic)"]
    text = markdown(header, rows, [False, False, True, True, True, True, True], footer=footer)
    ppo = HERE / "navix_ppo.json"
    if ppo.exists():
        done = json.loads(ppo.read_text())
        prow = []
        for env in ENVS:
            mine = [r for r in done if r["env"] == env]
            if mine:
                prow.append([family(env), str(len(mine)),
                             _cell([100 * r["deterministic"]["success_rate"] for r in mine]),
                             _cell([100 * r["sampled"]["success_rate"] for r in mine]),
                             _cell([100 * r["deterministic"]["collision_rate"] for r in mine]),
                             _cell([100 * r["train_success_last10pct"] for r in mine]),
                             f"{np.mean([r['train_seconds'] for r in mine]):.0f}"])
        text += "\n" + markdown(
            ["environment", "seeds", "success % (deterministic)", "success % (sampled)",
             "collisions % (deterministic)", "success % in training (last 10 %)", "seconds a run"], prow,
            [False] + [True] * 6,
            footer="Navix's own PPO (`navix.agents.PPO`) at its defaults, 1 M frames, the same two evaluations "
                   "(2048 episodes each). `python docs/results/navix/navix_ppo.py`, measured on "
                   f"{done[0].get('machine', 'this machine')}.")
    return text + "\n" + "; ".join(verdicts) + ".\n"


def render() -> None:
    """Publish the rows, write ``table.md`` from the results table and the learning curves from
    the runs' records."""
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rtmr.registry import family
    from rtmr.results.study import RUNS, publish
    from rtmr.sweep.specs import folder_name
    from rtmr.train.records import read_records
    from rtmr.viz.plots import mean_band

    if (OUT / "runs.csv").exists():
        print(f"published {publish([str(OUT)])} new rows to {RUNS}")
    if (OUT / "navix_ppo.json").exists():
        shutil.copyfile(OUT / "navix_ppo.json", HERE / "navix_ppo.json")
    text = table(RUNS)
    (HERE / "table.md").write_text(text)
    fig, axes = plt.subplots(1, len(ENVS), figsize=(10, 3.4), squeeze=False)
    for ax, env in zip(axes[0], ENVS):
        for method, colour in (("never", "#4a7ab5"), ("full", "#c8553d")):
            runs = sorted((OUT / folder_name(env) / method).glob("seed*[0-9]"))
            for kind, metric, style, label in (("eval", "eval/success_rate", "-", "deterministic"),
                                               ("train", "train/success_rate", ":", "sampled (training)")):
                curves = [[(r["step"], r[metric]) for r in read_records(run) if r["kind"] == kind and metric in r]
                          for run in runs]
                curves = [c for c in curves if c]
                if not curves:
                    continue
                n = min(len(c) for c in curves)
                x = [s for s, _ in curves[0][:n]]
                mean_band(ax, x, [[100 * c[i][1] for c in curves] for i in range(n)], colour, f"{method}, {label}",
                          style=style)
        ax.set_title(family(env), fontsize=9)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("success %")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "curves.png", dpi=120)
    print(text, end="")


def main() -> None:
    from rtmr.results.study import run_study

    run_study(__doc__, train, render)


if __name__ == "__main__":
    main()
