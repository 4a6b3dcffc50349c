"""The README's status table: the default worlds' result at the medium preset, every method paired
against ``full`` by seed, with the paper's numbers beside ours.

    python docs/results/status.py [RUNS_CSV]     # default docs/results/runs.csv; prints Markdown

Success rates in % of episodes: our mean ± 95 % Student-t half-width over seeds; ``full`` − the
method, paired by seed (bold where the interval leaves out 0); the paper's mean (Tables 1 and 2).
"""

from __future__ import annotations

import sys

from rtmr.eval.stats import mean_ci
from rtmr.results.report import by_seed, markdown, pair, paper_row
from rtmr.results.select import Selection, load, one
from rtmr.train.methods import method_label, paper_methods

WORLDS = ("Warehouse-v2", "Evade-v2")


def status(path: str) -> str:
    df = load([path])
    columns: list[list[str]] = []
    counts = []
    for env in WORLDS:
        rows = one(df, Selection.parse(env, "{}", "medium", "all", None, "20", 2048, training="{}"), path)
        seeds = by_seed(rows)
        counts.append(len(seeds["full"]))
        ours, diffs, paper = [], [], []
        for method in paper_methods():
            est = mean_ci([100 * r["success_rate"] for r in seeds[method].values()])
            plans = mean_ci([r["plans_per_episode"] for r in seeds[method].values()]).mean
            ours.append(f"{est.mean:.1f} ± {est.half_width:.1f} ({plans:.2f})")
            if method == "full":
                diffs.append("–")
            else:
                p = pair(seeds[method], seeds["full"], "success_rate", 100.0)
                cell = f"{p.difference:+.1f} ± {p.half_width:.1f}"
                diffs.append(f"**{cell}**" if p.beyond_noise else cell)
            theirs = paper_row(env, method)
            paper.append(f"{theirs[0]:.1f} ({theirs[4]:.2f})")
        columns += [ours, diffs, paper]
    header = ["method"]
    for env, n in zip(WORLDS, counts):
        header += [f"{env}: ours ({n} seeds)", "`full` − it", "paper"]
    body = [[method_label(m), *(c[i] for c in columns)] for i, m in enumerate(paper_methods())]
    return markdown(header, body, [False] + [True] * (len(header) - 1))


if __name__ == "__main__":
    print(status(sys.argv[1] if len(sys.argv) > 1 else "docs/results/runs.csv"), end="")
