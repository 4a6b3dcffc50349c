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
    for env in ENVS:
        subprocess.run(["rtmr", "reproduce", "--env", env, "--methods", "full,never", "--seeds", "5",
                        "--episodes", "2048", "--delay", "2", "--out", str(OUT), *FLAGS, *flags], check=True)


def render() -> None:
    from rtmr.eval.stats import mean_ci
    from rtmr.registry import family
    from rtmr.results.report import markdown
    from rtmr.results.select import load
    from rtmr.sweep.specs import folder_name

    rows, runs = [], {}
    df = load([str(OUT)])
    for env in ENVS:
        for method in ("never", "full"):
            cell = df[(df["env"] == env) & (df["method"] == method) & df["deterministic"]]
            if cell.empty:
                continue
            s = mean_ci(list(100 * cell["success_rate"]))
            p = mean_ci(list(cell["plans_per_episode"]))
            rows.append([family(env), method, str(len(cell)), f"{s.mean:.1f} ± {s.half_width:.1f}",
                         f"{p.mean:.2f} ± {p.half_width:.2f}"])
            runs[(env, method)] = sorted((OUT / folder_name(env) / method).glob("seed*"))
    footer = ("rtmr's PPO, quick preset's PPO settings, one stage of 1 M steps at δ = 2, r^p = 0; Table 3's final "
              "evaluation (deterministic, 2048 episodes per seed); mean ± 95 % Student-t half-width over seeds. "
              "`never`: the plan bit fixed at 0 (plain PPO). `python docs/results/navix/run.py`.")
    (HERE / "table.md").write_text(markdown(["environment", "method", "seeds", "success %", "plans / episode"], rows,
                                            [False, False, True, True, True], footer=footer))
    for env in ENVS:
        pairs = [(m, runs[(env, m)]) for m in ("never", "full") if runs.get((env, m))]
        if pairs:
            args = ["rtmr", "curves", *[str(r) for _, rs in pairs for r in rs], "--labels",
                    *[m for m, rs in pairs for _ in rs], "--metric", "success_rate",
                    "--out", str(HERE / f"{folder_name(env)}.png")]
            subprocess.run(args, check=True)
    print((HERE / "table.md").read_text(), end="")


def main() -> None:
    from rtmr.results.study import reproduce_flags, study_arguments

    args = study_arguments(__doc__)
    if not args.render:
        train(reproduce_flags(args))
    render()


if __name__ == "__main__":
    main()
