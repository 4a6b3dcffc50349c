"""The run folder's metric records: JSON lines, CSV and (optionally) TensorBoard.

Every record is a flat dict with ``kind`` (``train``, ``eval``, ``stage``), ``step`` (environment
steps trained on), ``stage``, ``delay``, ``seed`` and the metrics. All go to ``metrics.jsonl``;
``train`` and ``eval`` records also go to ``train.csv`` and ``eval.csv`` (one row per seed), and
scalars to TensorBoard event files under ``tb/seed<k>/`` (k the seed's value) when tensorboardX is installed.

On resumption, records newer than the checkpoint (written after it, before the interruption) are
dropped so that the files read as one uninterrupted run; TensorBoard is told the same through
``purge_step``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from rtmr.io import atomic_write

RECORDS = "metrics.jsonl"
CSV_KINDS = ("train", "eval")


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def read_records(run_dir: Path) -> list[dict[str, Any]]:
    """All records of a run, in order (a half-written last line is skipped)."""
    path = Path(run_dir) / RECORDS
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return out


def eval_curve(records: list[dict[str, Any]], metric: str, seed: int, start: int = 0) -> tuple[list[int], list[float]]:
    """A seed's in-training evaluations of ``eval/<metric>``: (steps, values), in order of stage and step,
    leaving out those before step ``start``.

    A stage's closing evaluation and the next stage's opening one share a step (the same policy at the old
    and the new δ): both are kept, the closing one first, so the step repeats and a curve shows the jump.
    """
    points = [(step, value) for _, step, _, value in _evaluations(records, metric, seed) if step >= start]
    return [step for step, _ in points], [value for _, value in points]


def _evaluations(records: list[dict[str, Any]], metric: str, seed: int) -> list[tuple[int, int, Any, float]]:
    """A seed's in-training evaluations of ``eval/<metric>`` as (stage, step, δ, value), in order of stage and step."""
    evaluations = [(r.get("stage", 0), r["step"], r.get("delay"), r[f"eval/{metric}"]) for r in records
                   if r.get("kind") == "eval" and r.get("seed") == seed and f"eval/{metric}" in r]
    return sorted(evaluations, key=lambda evaluation: evaluation[:2])


def seed_folders(method_folder: Path) -> list[Path]:
    """The ``seed<k>`` folders of a reproduction's method folder (``OUT/<env>/<method>``), by k.

    Only names ``seed`` and digits count: a folder that a resumed reproduction set aside
    (``seed0.incomplete-<time>``, an interrupted run with no checkpoint) holds records of the same
    seed and is not one of its runs.
    """
    found = [(int(f.name[len("seed"):]), f) for f in Path(method_folder).glob("seed*")
             if f.is_dir() and f.name[len("seed"):].isdigit()]
    return [f for _, f in sorted(found)]


def read_seed_records(run: Path) -> list[dict[str, Any]]:
    """The records of a run folder, or of every ``seed<k>`` folder of a reproduction's method folder
    (``OUT/<env>/<method>``, ``seed_folders``), as one run of all its seeds."""
    run = Path(run)
    folders = [run] if (run / RECORDS).exists() else [f for f in seed_folders(run) if (f / RECORDS).exists()]
    return [r for folder in folders for r in read_records(folder)]


def plan_bit_collapses(records: list[dict[str, Any]], seed: int, below: float = 0.05
                       ) -> list[tuple[int, int, Any, int | None]]:
    """Where a seed's plan bit collapsed: runs of consecutive in-training evaluations (in order of
    stage and step) that asked for fewer than ``below`` plans an episode.

    Returns:
        [(first step, last step, the first one's δ, the step of the next evaluation that asked again
        or None if none did)], in order.
    """
    points = _evaluations(records, "plans_per_episode", seed)
    spans: list[tuple[int, int, Any, int | None]] = []
    first = None
    for _, step, delay, plans in points + [(None, None, None, math.inf)]:
        if plans < below and first is None:
            first, last, first_delay = step, step, delay
        elif plans < below:
            last = step
        elif first is not None:
            spans.append((first, last, first_delay, step))
            first = None
    return spans


class Records:
    """Appends records to the run folder's files."""

    def __init__(self, run_dir: Path, seeds: list[int], tensorboard: bool, resume_step: int | None = None,
                 resume_count: int | None = None):
        """
        Args:
            run_dir: the run folder.
            seeds: the run's seed values, in order (records carry a ``seed`` field with one of them).
            tensorboard: also write TensorBoard event files, one folder per seed value.
            resume_step: drop records after this step (a resumed run), or None for a new run.
            resume_count: keep exactly the first this many records (the count the checkpoint saw;
                records written after it at the same step, such as a stage's start, are written
                again by the resumed run); None: keep every record up to ``resume_step``
                (checkpoints written before the count was saved).
        """
        self.run_dir = Path(run_dir)
        self.seeds = list(seeds)
        self.columns: dict[str, list[str]] = {}
        self.count = 0  # records in metrics.jsonl (what a checkpoint saved now would keep)
        if resume_step is not None:
            self._truncate(resume_step, resume_count)
        self.jsonl = open(self.run_dir / RECORDS, "a")
        self.csv_files = {kind: self._open_csv(kind) for kind in CSV_KINDS}
        self.tb = self._open_tensorboard(resume_step) if tensorboard else None
        self.tb_missing = tensorboard and self.tb is None

    def _truncate(self, step: int, count: int | None) -> None:
        kept = read_records(self.run_dir)
        if count is not None:
            kept = kept[:count]
        kept = [r for r in kept if r.get("step", 0) <= step and r.get("kind") != "final"]
        self.count = len(kept)
        atomic_write(self.run_dir / RECORDS, "".join(json.dumps(r) + "\n" for r in kept).encode())
        for kind in CSV_KINDS:
            rows = [r for r in kept if r.get("kind") == kind]
            path = self.run_dir / f"{kind}.csv"
            if not rows:
                path.unlink(missing_ok=True)
                continue
            columns = list(rows[0])
            buf = io.StringIO()
            writer = csv.DictWriter(buf, columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
            atomic_write(path, buf.getvalue().encode())

    def _open_csv(self, kind: str):
        path = self.run_dir / f"{kind}.csv"
        if path.exists() and path.stat().st_size > 0:
            with open(path, newline="") as f:
                self.columns[kind] = next(csv.reader(f))
        return open(path, "a", newline="")

    def _open_tensorboard(self, resume_step: int | None):
        try:
            from tensorboardX import SummaryWriter
        except ImportError:
            return None
        return {
            seed: SummaryWriter(str(self.run_dir / "tb" / f"seed{seed}"), purge_step=resume_step) for seed in self.seeds
        }

    def write(self, record: dict[str, Any]) -> None:
        record = {k: _clean(v) for k, v in record.items()}
        self.jsonl.write(json.dumps(record) + "\n")
        self.jsonl.flush()
        self.count += 1
        kind = record.get("kind")
        if kind in self.csv_files:
            f = self.csv_files[kind]
            if kind not in self.columns:
                self.columns[kind] = list(record)
                csv.writer(f).writerow(self.columns[kind])
            csv.DictWriter(f, self.columns[kind], extrasaction="ignore").writerow(record)
            f.flush()
        if self.tb is not None and kind in CSV_KINDS:
            writer = self.tb[int(record["seed"])]  # keyed by seed value, not position
            for k, v in record.items():
                if k in ("kind", "step", "seed") or not isinstance(v, (int, float)) or isinstance(v, bool):
                    continue
                name = k if "/" in k else f"{kind}/{k}"
                if kind == "eval" and not name.startswith("eval/"):
                    name = f"eval/{k}"
                writer.add_scalar(name, v, int(record["step"]))

    def close(self) -> None:
        self.jsonl.close()
        for f in self.csv_files.values():
            f.close()
        for w in (self.tb or {}).values():
            w.close()
