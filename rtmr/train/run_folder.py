"""A training run's folder: its config, checkpoints, records and final evaluation.

Layout::

    RUN/
      config.json            the resolved TrainConfig, its hash, versions and the stage schedule
      checkpoints/           <env_steps:012d>[-stage<i>].msgpack (``rtmr.train.checkpoint``)
      metrics.jsonl          every record; train.csv and eval.csv one row per seed; tb/seed<k>/
      final_eval.json        the final evaluation
      runs.csv               its evaluations as rows of the results table (written by the command
                             line: rtmr.results.table.write_folder)

A new run refuses a folder that already holds one; a resumed run must have the same config hash
as the folder and its newest checkpoint. A refused run changes nothing in the folder.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jax

import rtmr
from rtmr.core.validation import ConfigError
from rtmr.io import write_json
from rtmr.train import checkpoint as ckpt
from rtmr.train.config import TrainConfig, config_diff, config_hash, to_json
from rtmr.train.records import Records

CONFIG = "config.json"
FINAL_EVAL = "final_eval.json"


class RunFolder:
    """One run's folder (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.checkpoints = self.path / "checkpoints"

    def open(self, config: TrainConfig, resume: bool) -> dict[str, Any] | None:
        """Check the folder for ``config``; returns the decoded checkpoint to resume from, or None
        for a new run. Writes nothing (a new run's config is written by ``write_config``).

        Raises:
            ConfigError: a new run in a folder that holds one, or a resumption that does not fit
                (no config, another config, no checkpoint); ``CheckpointError`` for a corrupt one.
        """
        digest = config_hash(config)
        if not resume:
            if self.path.exists() and any(self.path.iterdir()):
                raise ConfigError(
                    f"out={str(self.path)!r} is not allowed: the folder already holds a run; pass --resume to "
                    "continue it or choose another --out"
                )
            return None
        config_path = self.path / CONFIG
        if not config_path.is_file():
            raise ConfigError(f"resume=True is not allowed: {self.path} has no config.json, so there is no run to resume")
        detail = self.mismatch(config)
        if detail is not None:
            raise ConfigError(f"cannot resume {self.path} with a different configuration: {detail}")
        found = ckpt.list_checkpoints(self.checkpoints)
        if not found:
            raise ConfigError(f"resume=True is not allowed: {self.checkpoints} holds no checkpoint yet")
        data = ckpt.read(found[-1].path)  # CheckpointError if corrupt: refuse rather than silently go back
        if data["config_hash"] != digest:
            raise ckpt.CheckpointError(f"checkpoint {found[-1].path} belongs to another configuration (config hash differs)")
        data["path"] = str(found[-1].path)
        return data

    def mismatch(self, config: TrainConfig) -> str | None:
        """None when the folder's config.json holds ``config`` (the same hash), else what differs,
        ``field: saved -> config`` (the preset, a label, left out). The folder must have a config.json."""
        saved = json.loads((self.path / CONFIG).read_text())
        if saved.get("config_hash") == config_hash(config):
            return None
        diff = config_diff(saved.get("config", {}), to_json(config))
        return "; ".join(d for d in diff if not d.startswith("preset:")) or "(hash differs)"

    def write_config(self, config: TrainConfig) -> None:
        spi = config.steps_per_iteration
        write_json(self.path / CONFIG, {
            "config_hash": config_hash(config),
            "config": to_json(config),
            "versions": {"rtmr": rtmr.__version__, "jax": jax.__version__},
            "steps_per_iteration": spi,
            "stages": [{"delay": s.delay, "iterations": s.iterations, "steps": s.iterations * spi}
                       for s in config.schedule],
        })

    def save(self, state: Any, meta: dict[str, Any], config: TrainConfig, stage_end: int | None, keep: int) -> Path:
        """A checkpoint of ``state``; periodic ones beyond the newest ``keep`` are deleted."""
        path = ckpt.save(self.checkpoints, state, meta, config_hash(config), stage_end)
        ckpt.prune(self.checkpoints, keep)
        return path

    def records(self, seeds: list[int], tensorboard: bool, resume_step: int | None,
                resume_count: int | None = None) -> Records:
        return Records(self.path, seeds, tensorboard, resume_step=resume_step, resume_count=resume_count)

    def write_final(self, summary: dict[str, Any]) -> None:
        write_json(self.path / FINAL_EVAL, summary)
