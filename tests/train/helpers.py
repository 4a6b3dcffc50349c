"""Shared helpers for the training tests: tiny configs on the toy maze."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from rtmr.train.config import EnvConfig, EvalConfig, NetworkConfig, PPOConfig, RunOptions, TrainConfig
from rtmr.train.curriculum import CurriculumConfig, Stage



def tiny_config(**changes) -> TrainConfig:
    """Toy maze, 8 environments, 64 steps per iteration, a three-stage curriculum of 2 iterations each."""
    config = TrainConfig(
        env=EnvConfig(name="ToyMaze-v0", options={"horizon": 20}),
        ppo=PPOConfig(num_envs=8, unroll_length=8, batch_size=4, num_minibatches=2, num_updates_per_batch=2),
        network=NetworkConfig(conv=((8, 3, 3),), hidden=32),
        curriculum=CurriculumConfig(stages=(Stage(2, 128), Stage(10, 128), Stage(20, 128))),
        eval=EvalConfig(num_evals=2, num_eval_envs=4, final_episodes=4),
        preset="test",
    )
    return dataclasses.replace(config, **changes)


def options(out: Path, **changes) -> RunOptions:
    return dataclasses.replace(RunOptions(out=out, progress=False, tensorboard=False, checkpoint_every_s=0), **changes)


def folder_digest(path: Path) -> dict[str, str]:
    """sha256 of every file under ``path`` (to show that nothing was overwritten)."""
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(path.rglob("*")) if p.is_file()}


def train_rows(records: list[dict]) -> list[dict]:
    """The train records without their wall-clock fields."""
    return [{k: v for k, v in r.items() if k not in ("time", "sps")} for r in records if r["kind"] == "train"]
