"""Trained at a fixed δ = 20 against trained with δ ~ uniform{10..30} (#32 item 4): Warehouse-v2
`full` at the medium preset, seeds 0-2, each evaluated at δ ∈ {5, 10, 20, 30, 40} and at δ ~
uniform{10..30} on Table 3's protocol (deterministic, 2048 episodes). The rule is in README.md,
written before any run.

    python docs/results/delays/robustness.py            # trains (resumable), evaluates, writes the page
    python docs/results/delays/robustness.py --render   # the page and figure from the results only

Runs go to results/delays/{fixed,drawn}/ (resumed by rtmr reproduce); the page and figure to
docs/results/delays/.
"""

from __future__ import annotations

import pathlib
import subprocess

HERE = pathlib.Path(__file__).parent
OUT = pathlib.Path("results/delays")
#: The medium preset's stages, the last one fixed or drawn (the same steps).
STAGES = {"fixed": ["2:2100000", "10:630000", "20:1470000"],
          "drawn": ["2:2100000", "10:630000", "uniform:10:30:1470000"]}
EVAL_DELAYS = ["5", "10", "20", "30", "40", "uniform:10:30"]
SEEDS = (0, 1, 2)
#: Where both trainings ran: the fixed arm is the medium preset's own configuration, whose seeds 0-1
#: were also trained on another machine (to other numbers), so the pairs are taken on this one.
MACHINE = "AMD EPYC, 2 cores"


def train_and_evaluate(flags: list[str]) -> None:
    from rtmr.eval.runs import evaluation_path

    for name, stages in STAGES.items():
        subprocess.run(["rtmr", "reproduce", "--env", "Warehouse-v2", "--preset", "medium", "--methods", "full",
                        "--seeds", str(len(SEEDS)), "--out", str(OUT / name), "--stages", *stages, *flags], check=True)
        for seed in SEEDS:
            run = OUT / name / "warehouse" / "full" / f"seed{seed}"
            for delay in EVAL_DELAYS:
                if not evaluation_path(run, delay, 2048, True).exists():
                    subprocess.run(["rtmr", "evaluate", str(run), "--delay", delay, "--episodes", "2048"], check=True)


def _series(path: str) -> dict:
    """{trained ("fixed" | "drawn"): {metric: [(evaluation δ, [value per seed])]}} over the seeds
    both trainings have at that δ, from the results table ``path``."""
    from rtmr.results.select import load

    df = load([path])
    df = df[(df["env"] == "Warehouse-v2") & (df["options"] == "{}") & (df["preset"] == "medium")
            & (df["method"] == "full") & df["deterministic"] & (df["episodes"] == 2048) & (df["machine"] == MACHINE)]
    # fixed: the preset's own stages (no training setting beyond it); drawn: the last stage drawn
    df = df[(df["training"] == "{}") | df["training"].str.contains("uniform:10:30")]
    df = df.assign(trained=["drawn" if "uniform" in t else "fixed" for t in df["training"]])
    series: dict = {"fixed": {}, "drawn": {}}
    for delay in EVAL_DELAYS:
        per = {k: {int(r["seed"]): r for r in g.to_dict("records")}
               for k, g in df[df["delay"] == delay].groupby("trained")}
        if set(per) != {"fixed", "drawn"}:
            continue
        seeds = sorted(set(per["fixed"]) & set(per["drawn"]))
        for metric, scale in (("success_rate", 100.0), ("plans_per_episode", 1.0)):
            for k in ("fixed", "drawn"):
                series[k].setdefault(metric, []).append((delay, [scale * per[k][s][metric] for s in seeds]))
    return series


def table(path: str) -> str:
    """The page ``table.md`` from the results table ``path`` (docs/results/pages.py remakes it)."""
    from rtmr.results.report import markdown, paired_columns

    series = _series(path)
    rows = []
    for i, (delay, _) in enumerate(series["fixed"].get("success_rate", [])):
        line = [delay]
        for metric, digits in (("success_rate", 1), ("plans_per_episode", 2)):
            a, b = series["fixed"][metric][i][1], series["drawn"][metric][i][1]
            line += paired_columns(a, b, digits)
        rows.append(line)
    fixed_delays = [i for i, (d, _) in enumerate(series["fixed"].get("success_rate", [])) if d.isdigit()]
    if fixed_delays:  # the rule's statistic: per seed, success averaged over the fixed evaluation δ
        line = [f"**mean over δ {', '.join(series['fixed']['success_rate'][i][0] for i in fixed_delays)}** (the rule)"]
        for metric, digits in (("success_rate", 1), ("plans_per_episode", 2)):
            a, b = ([sum(v) / len(v) for v in zip(*(series[k][metric][i][1] for i in fixed_delays))]
                    for k in ("fixed", "drawn"))
            line += paired_columns(a, b, digits)
        rows.append(line)
    header = ["evaluated at δ", "success: trained at 20", "trained at uniform{10..30}", "drawn − fixed (paired)",
              "plans: trained at 20", "trained at uniform{10..30}", "drawn − fixed (paired)"]
    footer = ("Warehouse-v2 `full`, medium preset (the last stage fixed at 20 or drawn from uniform{10..30}), seeds "
              f"{', '.join(map(str, SEEDS))}, both trained on the {MACHINE}, Table 3's evaluation (deterministic, 2048 episodes per seed and δ); "
              "mean ± 95 % Student-t half-width over seeds; bold: the paired difference is beyond the noise. "
              "`python docs/results/delays/robustness.py`.")
    return markdown(header, rows, [False] + [True] * 6, footer=footer)


def render() -> None:
    """Publish the rows, write ``table.md`` from the results table and the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rtmr.results.study import RUNS, publish
    from rtmr.viz.plots import mean_band

    folders = [str(OUT / name) for name in STAGES if (OUT / name / "runs.csv").exists()]
    if folders:
        print(f"published {publish(folders)} new rows to {RUNS}")
    (HERE / "table.md").write_text(table(RUNS))
    series = _series(RUNS)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, (metric, label) in zip(axes, (("success_rate", "success %"), ("plans_per_episode", "plans / episode"))):
        for k, colour in (("fixed", "#4a7ab5"), ("drawn", "#c8553d")):
            points = [(d, v) for d, v in series[k].get(metric, []) if d.isdigit()]
            if not points:
                continue
            mean_band(ax, [int(d) for d, _ in points], [v for _, v in points], colour,
                      f"trained at {'20' if k == 'fixed' else 'uniform{10..30}'}", style="o-", alpha=0.2)
        ax.set_xlabel("evaluation δ (fixed)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "robustness.png", dpi=120)
    print((HERE / "table.md").read_text(), end="")


def main() -> None:
    from rtmr.results.study import run_study

    run_study(__doc__, train_and_evaluate, render)


if __name__ == "__main__":
    main()
