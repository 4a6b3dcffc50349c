"""Every shortlisted world trained at the paper's scale, judged by the training criterion (#31):
one table and one picture of where each world fails.

    python docs/results/worlds/shortlist.py [RUNS_CSV]   # default docs/results/runs.csv

The runs are the rows of the results table at the paper preset, seed 0, Table 3's evaluation at
δ = 20, of Freeze, Avoid and Fixed (20) on the worlds the grid, the denser-floor and the lane
screens shortlisted (``pages.GRID_WORLDS``, ``pages.AISLE_WORLDS``, ``pages.LANE_WORLDS``), with the
collision refund (Warehouse-v2) or without it (Warehouse-v1's R_e). Each world's parts are ``confirm.parts``, the
criterion written in README.md before any of them ran. Prints the table (Markdown) and writes
``shortlist.png``: success against collisions per run, the criterion's regions shaded, and the
line below which a run times out in more than 5 % of episodes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rtmr.results.scripts import load_script
from rtmr.train.methods import parse_method

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
METHODS = ("freeze", "avoid", "fixed-clock-20")
#: The R_e of each environment version, as the page names it.
R_E = {"Warehouse-v2": "with the collision refund (Warehouse-v2)", "Warehouse-v1": "without it (Warehouse-v1's R_e)"}


def worlds() -> dict[str, str]:
    """{options as runs.csv writes them: the world's name on README.md}, in the shortlists' order:
    the grid's G8 and G8b, the denser-floor shortlist's 1-5 and the lane shortlist's L1-L4."""
    pages = load_script(ROOT / "docs" / "results" / "pages.py", "results_pages")
    return {**{options: key.capitalize() for key, options in pages.GRID_WORLDS.items()},
            **{options: str(i) for i, options in enumerate(pages.AISLE_WORLDS.values(), 1)},
            **{options: key.capitalize() for key, options in pages.LANE_WORLDS.items()}}


def runs(path: str | Path, options: list[str]):
    """The criterion's runs on the worlds ``options``: runs.csv rows (one per run,
    ``rtmr.results.select.earliest``)."""
    from rtmr.results.select import earliest, load

    df = earliest(load([str(path)]))
    keep = (df["env"].isin(list(R_E)) & (df["preset"] == "paper") & df["options"].isin(options)
            & df["method"].isin(METHODS) & (df["seed"] == 0) & (df["delay"] == "20") & df["deterministic"]
            & (df["episodes"] == 2048))
    return df[keep].reset_index(drop=True)


def judged(path: str | Path) -> list[dict]:
    """One entry per (R_e, world) that has runs: its name, options, the methods' rates in percent
    and the criterion's parts (``confirm.parts``), in the order of R_E and the shortlists."""
    confirm = load_script(HERE / "confirm.py", "worlds_confirm")
    names = worlds()
    df = runs(path, list(names))
    out = []
    for env in R_E:
        for options, name in names.items():
            rows = df[(df["env"] == env) & (df["options"] == options)]
            if rows.empty:
                continue
            rates = {r["method"]: {"success": 100 * r["success_rate"], "collision": 100 * r["collision_rate"],
                                   "timeout": 100 * r["timeout_rate"], "plans": r["plans_per_episode"]}
                     for _, r in rows.iterrows()}
            out.append({"env": env, "name": name, "options": options,
                        "rates": {m: rates[m] for m in METHODS if m in rates}, "parts": confirm.parts(rates)})
    return out


def part_name(name: str) -> str:
    """``confirm.parts``' key -> its short name: ``"1"``, ``"3"``, ``"4 (Freeze)"``."""
    number, method = name.split()[:2]
    return f"4 ({parse_method(method).short_label})" if number == "4" else number


def table(path: str | Path = "docs/results/runs.csv") -> str:
    from rtmr.results.report import markdown

    rows = []
    for w in judged(path):
        cells = [w["name"], " ".join(f"`{k}={v}`" for k, v in json.loads(w["options"]).items()), R_E[w["env"]]]
        for m in METHODS:
            r = w["rates"].get(m)
            cells.append(f"{r['success']:.1f} / {r['collision']:.1f} / {r['timeout']:.1f} ({r['plans']:.2f})"
                         if r else "not trained")
        fails = [f"{part_name(name)} by {short:.1f}" for name, (ok, short) in w["parts"].items() if not ok]
        cells.append("; ".join(fails) or "none so far")
        rows.append(cells)
    intro = ("Made by `python docs/results/worlds/shortlist.py` from [../runs.csv](../runs.csv): every world "
             "a screen shortlisted and trained at the paper preset, seed 0, Table 3's evaluation (2048 "
             "episodes, δ = 20, deterministic). Rates are success / collisions / time-outs in % (plans an "
             "episode); the parts are the training criterion's ([README.md](README.md), \"The grid screen and "
             "its criterion\"; part 4: every method times out in at most 5 %), each failing part with the "
             "points it misses by (a world ends on seed 0 at more than 1). One seed each, so no interval. "
             "The picture: [shortlist.png](shortlist.png).")
    header = ["world", "options", "R_e", "Freeze", "Avoid", "Fixed (20)", "parts failed (points)"]
    return markdown(header, rows, [False] * 3 + [True] * 3 + [False], intro=intro)


def figure(path: str | Path = "docs/results/runs.csv", out: str | Path = HERE / "shortlist.png") -> None:
    from rtmr.results.report import paper_row
    from rtmr.viz.plots import _pyplot

    plt = _pyplot()
    marker = {"freeze": "o", "avoid": "^", "fixed-clock-20": "s"}
    #: (robot routes, view): colour; robots keep to lanes unless a world's options say otherwise.
    colour = {("floor", 4): "tab:red", ("floor", 6): "tab:orange", ("floor", 8): "tab:blue",
              ("lanes", 4): "tab:brown"}
    every = judged(path)
    fig, axes = plt.subplots(1, len(R_E), figsize=(11, 5.2), sharey=True)
    for ax, env in zip(axes, R_E):
        ax.axvspan(80, 95, color="tab:green", alpha=0.08, lw=0)
        ax.fill_between([0, 80], 20, 100, color="tab:purple", alpha=0.07, lw=0)
        ax.plot([0, 95], [95, 0], "k--", lw=0.8)
        ax.text(2, 90, "time-outs over 5 % below the dashed line", fontsize=7.5, color="0.3")
        ax.text(81, 96, "Fixed (20)\n80-95 %", fontsize=7.5, color="tab:green", va="top")
        ax.text(2, 22, "Freeze: ≥ 20 % hit, ≤ 80 % success", fontsize=7.5, color="tab:purple")
        for m in METHODS:
            p = paper_row("Warehouse-v2", m)
            ax.plot(p[0], p[2], marker="*", color="k", ms=11, ls="none")
            ax.annotate(f"paper's {parse_method(m).short_label}", (p[0], p[2]), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
        for w in (w for w in every if w["env"] == env):
            options = json.loads(w["options"])
            kind = (options.get("robot_routes", "lanes"), options.get("view_size"))
            for m, r in w["rates"].items():
                ax.plot(r["success"], r["collision"], marker=marker[m], color=colour[kind], ms=8, ls="none",
                        mec="k", mew=0.5)
                ax.annotate(w["name"], (r["success"], r["collision"]), textcoords="offset points", xytext=(5, -9),
                            fontsize=7.5)
        ax.set(xlim=(0, 100), ylim=(0, 100), xlabel="success (%)", title=f"R_e {R_E[env]}")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("collisions (%)")
    handles = [plt.Line2D([], [], marker=marker[m], color="0.5", ls="none", mec="k", label=parse_method(m).short_label)
               for m in METHODS]
    floors = {"floor": "open floor", "lanes": "robots in lanes"}
    handles += [plt.Line2D([], [], marker="o", color=c, ls="none", label=f"{view}-pixel view, {floors[routes]}")
                for (routes, view), c in colour.items()]
    handles += [plt.Line2D([], [], marker="*", color="k", ls="none", ms=11, label="the paper (Table 1)")]
    fig.legend(handles=handles, loc="lower center", ncol=8, fontsize=7.5, frameon=False)
    fig.suptitle("Shortlisted worlds at the paper's scale (seed 0): where each run lies against the criterion",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    source = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "docs" / "results" / "runs.csv")
    figure(source)
    print(table(source), end="")
