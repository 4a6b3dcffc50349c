"""Learning curves from run folders (``metrics.jsonl``), as a PNG.

    python -m rtmr.train.curves runs/warehouse-full-quick-s0 runs/warehouse-freeze-quick-s0 \
        --out docs/training_quick_warehouse.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rtmr.train.records import read_records


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(values) < window:
        return values
    kernel = np.ones(window) / window
    padded = np.concatenate([np.full(window - 1, values[0]), values])
    return np.convolve(padded, kernel, mode="valid")


def plot_runs(runs: list[Path], out: Path, labels: list[str] | None = None, window: int = 8, title: str | None = None) -> Path:
    """Training success and collision rates (smoothed over ``window`` iterations) and the
    deterministic evaluations, per run, with the curriculum's stage boundaries."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = labels or [Path(r).name for r in runs]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    boundaries: set[int] = set()
    for run, label, color in zip(runs, labels, plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        records = [r for r in read_records(Path(run)) if r.get("seed", 0) == 0]
        train = [r for r in records if r["kind"] == "train"]
        evals = [r for r in records if r["kind"] == "eval"]
        boundaries |= {r["step"] for r in records if r["kind"] == "stage" and r["event"] == "start" and r["step"] > 0}
        steps = np.array([r["step"] for r in train]) / 1e6
        for ax, name in zip(axes, ("success", "collision")):
            key = f"train/{name}"
            if train and key in train[0]:
                ax.plot(steps, _smooth(np.array([r[key] for r in train]), window), color=color, label=f"{label} (training)")
            key = f"eval/{name}"
            if evals and key in evals[0]:
                ax.plot([r["step"] / 1e6 for r in evals], [r[key] for r in evals], "o--", color=color, alpha=0.7,
                        label=f"{label} (deterministic eval)")
    for ax, name in zip(axes, ("success rate", "collision rate")):
        for b in sorted(boundaries):
            ax.axvline(b / 1e6, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("environment steps (millions)")
        ax.set_ylabel(name)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description="Plot learning curves of rtmr run folders.")
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--labels", nargs="*", default=None)
    parser.add_argument("--window", type=int, default=8)
    parser.add_argument("--title", default=None)
    args = parser.parse_args()
    print(plot_runs(args.runs, args.out, args.labels, args.window, args.title))


if __name__ == "__main__":
    main()
