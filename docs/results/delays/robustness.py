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


def render() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rtmr.eval.stats import mean_ci
    from rtmr.results.report import markdown
    from rtmr.results.select import load

    df = load([str(OUT / "fixed"), str(OUT / "drawn")])
    df = df[df["deterministic"] & (df["episodes"] == 2048) & (df["method"] == "full")]
    df = df.assign(trained=["drawn" if "uniform" in t else "fixed" for t in df["training"]])
    rows, series = [], {"fixed": {}, "drawn": {}}
    for delay in EVAL_DELAYS:
        cell = df[df["delay"] == delay]
        per = {k: {int(r["seed"]): r for r in g.to_dict("records")} for k, g in cell.groupby("trained")}
        if set(per) != {"fixed", "drawn"}:
            continue
        seeds = sorted(set(per["fixed"]) & set(per["drawn"]))
        line = [delay]
        for metric, scale in (("success_rate", 100.0), ("plans_per_episode", 1.0)):
            a = [scale * per["fixed"][s][metric] for s in seeds]
            b = [scale * per["drawn"][s][metric] for s in seeds]
            ea, eb, ed = mean_ci(a), mean_ci(b), mean_ci([y - x for x, y in zip(a, b)])
            bold = "**" if abs(ed.mean) > ed.half_width else ""
            line += [f"{ea.mean:.1f} ± {ea.half_width:.1f}" if scale > 1 else f"{ea.mean:.2f} ± {ea.half_width:.2f}",
                     f"{eb.mean:.1f} ± {eb.half_width:.1f}" if scale > 1 else f"{eb.mean:.2f} ± {eb.half_width:.2f}",
                     f"{bold}{ed.mean:+.1f} ± {ed.half_width:.1f}{bold}" if scale > 1
                     else f"{bold}{ed.mean:+.2f} ± {ed.half_width:.2f}{bold}"]
            for k, values in (("fixed", a), ("drawn", b)):
                series[k].setdefault(metric, []).append((delay, values))
        rows.append(line)
    header = ["evaluated at δ", "success: trained at 20", "trained at uniform{10..30}", "drawn − fixed (paired)",
              "plans: trained at 20", "trained at uniform{10..30}", "drawn − fixed (paired)"]
    footer = ("Warehouse-v2 `full`, medium preset (the last stage fixed at 20 or drawn from uniform{10..30}), seeds "
              f"{', '.join(map(str, SEEDS))}, Table 3's evaluation (deterministic, 2048 episodes per seed and δ); "
              "mean ± 95 % Student-t half-width over seeds; bold: the paired difference is beyond the noise. "
              "`python docs/results/delays/robustness.py`.")
    (HERE / "table.md").write_text(markdown(header, rows, [False] + [True] * 6, footer=footer))
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, (metric, label) in zip(axes, (("success_rate", "success %"), ("plans_per_episode", "plans / episode"))):
        for k, colour in (("fixed", "#4a7ab5"), ("drawn", "#c8553d")):
            points = [(d, v) for d, v in series[k].get(metric, []) if d.isdigit()]
            if not points:
                continue
            x = [int(d) for d, _ in points]
            stats = [mean_ci(v) for _, v in points]
            m = [e.mean for e in stats]
            h = [e.half_width for e in stats]
            ax.plot(x, m, "o-", color=colour, label=f"trained at {'20' if k == 'fixed' else 'uniform{10..30}'}")
            ax.fill_between(x, [a - b for a, b in zip(m, h)], [a + b for a, b in zip(m, h)], color=colour, alpha=0.2)
        ax.set_xlabel("evaluation δ (fixed)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "robustness.png", dpi=120)
    print((HERE / "table.md").read_text(), end="")


def main() -> None:
    from rtmr.results.study import reproduce_flags, study_arguments

    args = study_arguments(__doc__)
    if not args.render:
        train_and_evaluate(reproduce_flags(args))
    render()


if __name__ == "__main__":
    main()
