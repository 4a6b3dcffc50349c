"""What a person watching a run sees: a rich progress bar and log lines for the events.

The bar shows environment steps done of the total, steps per second, the stage (δ), the time
left, and the latest success and collision rates (training episodes). Stage boundaries,
evaluations and checkpoints are printed as log lines above it, so they also appear when the
output is not a terminal (where the bar itself stays quiet).
"""

from __future__ import annotations

import sys
import time
from typing import Any


def _rate(metrics: dict[str, float], name: str) -> str:
    value = metrics.get(name)
    return "  -  " if value is None else f"{100 * value:5.1f}%"


class Progress:
    """A progress display; ``enabled=False`` keeps only the log lines."""

    def __init__(self, total_steps: int, done_steps: int, enabled: bool = True):
        from rich.console import Console

        self.console = Console(stderr=True, log_path=False)
        self.enabled = enabled and sys.stderr.isatty()
        self.total = total_steps
        self.start_steps = done_steps
        self.start_time = time.monotonic()
        self.bar = None
        self.sps: float | None = None
        if self.enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress as RichProgress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = RichProgress(
                TextColumn("[bold]{task.fields[stage]}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("steps"),
                TextColumn("{task.fields[sps]} steps/s"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                TextColumn("success {task.fields[success]}  collision {task.fields[collision]}"),
                console=self.console,
                transient=False,
            )
            self.task = self.bar.add_task(
                "train", total=total_steps, completed=done_steps, stage="", sps="-", success="  -  ", collision="  -  "
            )
            self.bar.start()

    def log(self, message: str) -> None:
        self.console.log(message)

    def update(self, steps: int, stage: str, metrics: dict[str, Any], sps: float | None = None) -> None:
        """``sps``: the latest iteration's steps per second (smoothed here); None: since the start."""
        if sps is None:
            sps = self._rate_since_start(steps)
        else:
            self.sps = sps if self.sps is None else 0.8 * self.sps + 0.2 * sps
            sps = self.sps
        if self.bar is not None:
            self.bar.update(
                self.task,
                completed=steps,
                stage=stage,
                sps=f"{sps:,.0f}",
                success=_rate(metrics, "train/success_rate"),
                collision=_rate(metrics, "train/collision_rate"),
            )

    def _rate_since_start(self, steps: int) -> float:
        """Steps per second since this process started (0 before any time has passed)."""
        elapsed = time.monotonic() - self.start_time
        return (steps - self.start_steps) / elapsed if elapsed > 0 else 0.0

    def position(self, steps: int) -> str:
        """Where the run stands, for log lines (which are all a log file gets): the share of the
        total done, the steps per second (smoothed over the latest iterations, or since this
        process started) and the time left at that rate."""
        sps = self._rate_since_start(steps) if self.sps is None else self.sps
        left = max(self.total - steps, 0)
        eta = "?" if sps <= 0 else duration(left / sps)
        return f"{100 * steps / max(self.total, 1):.1f} % of {self.total:,} steps, {sps:,.0f} steps/s, {eta} left"

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def duration(seconds: float) -> str:
    """A duration as every progress line writes it: 12 s, 7 min, 1 h 05 min."""
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes = seconds // 60
    if minutes < 60:
        return f"{minutes} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"
