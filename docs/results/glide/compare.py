"""The paper's comparison on Glide (#34 item 4): every method at the quick preset with Table 3's
evaluation (deterministic, 2048 episodes; README.md says why not medium), seeds 0-2, on
the world the screen chose (README.md: the nearest shortlisted world of
``../worlds/grid/glide.json``), registered as Glide-v1; then `full` with a planner of twice the
samples, so twice the work and a final δ of 40 instead of 20 (δ from the work: README.md).

    python docs/results/glide/compare.py [--ray]   # trains (resumable), evaluates, writes the page
    python docs/results/glide/compare.py --render  # the page from the results only

Runs go to results/glide/{methods,planner}/ (resumed by rtmr reproduce); the rows to
docs/results/runs.csv, the pages through docs/results/pages.py (methods/table.md,
methods_against_full.md) and ``table`` below (planner_to_default.md).
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("results/glide")
GRID = HERE.parent / "worlds" / "grid" / "glide.json"
SEEDS = 3
#: The quick preset's steps; the planner arm's last stage is at δ = 40 (twice the work of the default).
STAGES = {"default": ["2:500000", "10:150000", "20:350000"], "planner": ["2:500000", "10:150000", "40:350000"]}
PRESET = "quick"
#: Table 3's evaluation on top of the quick preset's training.
EVALUATION = ["--deterministic", "--final-episodes", "2048", "--episodes", "2048"]
DOUBLED = {"plan_samples": 512}
#: The registered world the comparison runs on: its settings are the screen's choice (checked).
ENV = "Glide-v1"


def world() -> dict:
    """The settings of the world the screen chose (README.md's rule): the shortlisted world of the
    grid nearest the paper's anchors, the larger view first on a tie; {} (Glide-v0 as it is) if
    none is shortlisted or the grid has not run."""
    sys.path.insert(0, str(HERE.parent / "worlds"))
    from grid_screen import cells, judge, key

    if not GRID.exists():
        return {}
    saved = json.loads(GRID.read_text())["worlds"]
    judged = [(judge("glide", saved[key(c)]), c) for c in cells("glide") if key(c) in saved]
    short = sorted((j["distance"], -c["view_size"], json.dumps(c, sort_keys=True)) for j, c in judged if j["shortlisted"])
    return json.loads(short[0][2]) if short else {}


def options(settings: dict) -> list[str]:
    return ["--options", *(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in settings.items())] if settings else []


def train_and_evaluate(flags: list[str]) -> None:
    from rtmr.versions import VERSIONS

    chosen = world()
    if chosen != VERSIONS[ENV]:
        raise SystemExit(f"the screen chose {chosen or 'no world'}, but {ENV} is {VERSIONS[ENV]}: register the choice first")
    common = ["rtmr", "reproduce", "--env", ENV, "--preset", PRESET, "--seeds", str(SEEDS), *EVALUATION, *flags]
    subprocess.run([*common, "--methods", "all", "--out", str(OUT / "methods")], check=True)
    subprocess.run([*common, "--methods", "full", "--out", str(OUT / "planner"), "--stages", *STAGES["planner"],
                    "--delay", "40", *options(DOUBLED)], check=True)


def table(path: str) -> str:
    """``planner_to_default.md`` from the results table ``path``: `full` with the default planner
    (δ = 20) and with twice the samples (δ = 40), paired by seed."""
    from rtmr.results.report import markdown, paired_columns
    from rtmr.results.select import earliest, load

    df = earliest(load([path]))  # one row per run: the first published, where a run was repeated elsewhere
    df = df[(df["env"] == ENV) & (df["preset"] == PRESET) & (df["method"] == "full") & df["deterministic"]
            & (df["episodes"] == 2048)]
    settings_of = df["options"].map(lambda o: {k: v for k, v in json.loads(o).items() if k != "plan_cost"})
    rows_of = {}
    for name, settings, delay in (("default", {}, "20"), ("planner", DOUBLED, "40")):
        sel = df[(df["delay"] == delay) & settings_of.map(lambda o, want=settings: o == want).astype(bool)]
        rows_of[name] = {int(r["seed"]): r for r in sel.to_dict("records")}
    seeds = sorted(set(rows_of["default"]) & set(rows_of["planner"]))
    rows = []
    for metric, scale, digits, label in (("success_rate", 100, 1, "success %"), ("collision_rate", 100, 1, "collision %"),
                                         ("timeout_rate", 100, 1, "time-out %"), ("plans_per_episode", 1, 2, "plans / episode")):
        a = [scale * rows_of["default"][s][metric] for s in seeds]
        b = [scale * rows_of["planner"][s][metric] for s in seeds]
        if not seeds:
            continue
        rows.append([label, *paired_columns(a, b, digits)])
    header = ["metric", "default MPPI (256 samples), δ = 20", "512 samples, δ = 40", "difference (paired by seed)"]
    footer = (f"{ENV} `full`, quick preset (the last stage at the planner's δ), seeds {', '.join(map(str, seeds))}; "
              "Table 3's evaluation "
              "(deterministic, 2048 episodes per seed, at the planner's own δ); mean ± 95 % Student-t half-width over "
              "seeds; bold: the paired difference is beyond the noise. `python docs/results/glide/compare.py`.")
    return markdown(header, rows, [False, True, True, True], footer=footer)


def render() -> None:
    """Publish the rows and write ``planner_to_default.md``."""
    from rtmr.results.study import RUNS, publish

    folders = [str(OUT / name) for name in ("methods", "planner") if (OUT / name / "runs.csv").exists()]
    if folders:
        print(f"published {publish(folders)} new rows to {RUNS}")
    (HERE / "planner_to_default.md").write_text(table(RUNS))
    print((HERE / "planner_to_default.md").read_text(), end="")


def main() -> None:
    from rtmr.results.study import run_study

    run_study(__doc__, train_and_evaluate, render)


if __name__ == "__main__":
    main()
