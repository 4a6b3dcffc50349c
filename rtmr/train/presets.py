"""Presets: named starting points for a ``TrainConfig``.

* ``paper``: Table 3 and the curriculum of Section 6.2 exactly: PPO at 512 environments, 32-step
  unrolls, 8 minibatches of 256 sequences, 4 passes, lr 3e-4, γ 0.99, ε 0.2, no entropy bonus,
  10 deterministic evaluations per stage; stages (δ, steps) = (2, 1e7), (10, 1e7), (20, 3e7);
  final evaluation on 2048 episodes at δ = 20.
* ``quick``: minutes a run on a 2-core CPU. Differs from Table 3 so that learning shows
  sooner and a whole reproduction (7 methods x 2 environments x 3 seeds) fits an afternoon: 64
  environments, 16 minibatches of 32 sequences, 2 passes (32 Adam steps per 16,384-step iteration,
  4x more per sample than Table 3), lr 5e-4, the curriculum shortened to (2, 0.5M), (10, 0.15M),
  (20, 0.35M) steps, 3 evaluations per stage of 64 episodes, a final evaluation on 512 episodes, and
  **sampled (not deterministic) evaluation**: at this scale the learned request probability stays
  below 1/2 on every step, so the most likely joint action never asks for a plan and the
  deterministic policy shows none of the planning the trained policy does (``docs/training.md``).
* ``medium``: at most 15 minutes a run on a 2-core CPU with Table 3's deterministic evaluation on
  2048 final episodes: quick's PPO settings at 4.2 M steps, (2, 2.1M), (10, 0.63M), (20, 1.47M)
  (``docs/results/medium/README.md`` has the criterion it was chosen by).
* ``smoke``: seconds; for tests only: a handful of environments and iterations and a tiny network.

Command-line overrides are applied on top (``rtmr.train.commands``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Literal, get_args

from rtmr.core.validation import require
from rtmr.train.config import EnvConfig, EvalConfig, NetworkConfig, PPOConfig, TrainConfig
from rtmr.train.curriculum import CurriculumConfig, Stage
from rtmr.versions import NEWEST

#: The presets' names, for the command lines (``rtmr train --preset``, ``rtmr reproduce --preset``).
PresetName = Literal["smoke", "quick", "medium", "paper"]
PRESETS: tuple[str, ...] = get_args(PresetName)


def paper() -> TrainConfig:
    """Table 3 and the curriculum (2, 1e7), (10, 1e7), (20, 3e7)."""
    return TrainConfig(preset="paper")


def quick() -> TrainConfig:
    """Minutes on a 2-core CPU; see the module docstring for how it differs from Table 3."""
    return TrainConfig(
        ppo=PPOConfig(
            num_envs=64,
            learning_rate=5e-4,
            batch_size=32,
            num_minibatches=16,
            num_updates_per_batch=2,
        ),
        curriculum=CurriculumConfig(stages=(Stage(2, 500_000), Stage(10, 150_000), Stage(20, 350_000))),
        eval=EvalConfig(num_evals=3, num_eval_envs=64, final_episodes=512, deterministic=False),
        preset="quick",
    )


def medium() -> TrainConfig:
    """At most 15 minutes a run on a 2-core CPU (measured: ``docs/results/README.md``), with Table 3's evaluation
    (deterministic, 2048 final episodes): quick's PPO settings at 4.2× quick's steps. Table 3's own
    PPO at a tenth of the paper's steps was tried first and failed the criterion written for this
    choice (``docs/results/medium/README.md``)."""
    q = quick()
    return dataclasses.replace(
        q,
        curriculum=CurriculumConfig(stages=MEDIUM_STAGES),
        eval=EvalConfig(num_evals=3, num_eval_envs=128, final_episodes=2048, deterministic=True),
        preset="medium",
    )


#: quick's curriculum scaled to 4.2 M steps (``scale_stages``): 260 iterations, 8,320 Adam steps.
MEDIUM_STAGES = (Stage(2, 2_100_000), Stage(10, 630_000), Stage(20, 1_470_000))


def smoke() -> TrainConfig:
    """Seconds: for tests and for checking that a command line works."""
    return TrainConfig(
        ppo=PPOConfig(num_envs=8, unroll_length=8, batch_size=4, num_minibatches=4, num_updates_per_batch=2),
        network=NetworkConfig(conv=((8, 3, 3),), hidden=32),
        curriculum=CurriculumConfig(stages=(Stage(2, 256), Stage(10, 256), Stage(20, 256))),
        eval=EvalConfig(num_evals=2, num_eval_envs=8, final_episodes=8),
        preset="smoke",
    )


@dataclasses.dataclass(frozen=True)
class Preset:
    """A preset: its ``TrainConfig`` and what a sweep of it (``rtmr reproduce``) runs by default."""

    build: Callable[[], TrainConfig]
    seeds: int
    """Seeds per method (the paper: 20)."""
    episodes: int
    """Evaluation episodes per seed of a sweep's final evaluation."""
    assumed_sps: float
    """Training speed assumed for a sweep's first time estimate, before any run is measured
    (steps per second, one seed, 2-core CPU)."""


SWEEPS = {
    "smoke": Preset(smoke, seeds=2, episodes=16, assumed_sps=2000.0),
    "quick": Preset(quick, seeds=3, episodes=512, assumed_sps=3000.0),
    "medium": Preset(medium, seeds=5, episodes=2048, assumed_sps=6000.0),
    "paper": Preset(paper, seeds=20, episodes=2048, assumed_sps=3000.0),
}
assert tuple(SWEEPS) == PRESETS


def check_preset(name: str) -> str:
    """``name`` if it is a preset's, else ``ConfigError`` naming the presets."""
    require(name in PRESETS, "preset", name, f"one of {', '.join(PRESETS)}")
    return name


def preset(name: str, env: str = NEWEST["warehouse"], method: str = "full", seed: int = 0, num_seeds: int = 1) -> TrainConfig:
    """The preset ``name`` for an environment and method."""
    config = SWEEPS[check_preset(name)].build()
    return dataclasses.replace(config, env=EnvConfig(name=env), method=method, seed=seed, num_seeds=num_seeds)


def beyond_preset(config: TrainConfig) -> dict[str, Any]:
    """The settings of a ``TrainConfig`` beyond its preset's, other than the environment, method
    and seeds (a row's ``env``, ``options``, ``method`` and ``seed``): ``{"ppo.learning_rate": 0.001}``."""
    from rtmr.train.config import to_json

    plain = to_json(preset(config.preset))
    ours = to_json(config)
    out: dict[str, Any] = {}

    def walk(a: Any, b: Any, prefix: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{prefix}{k}.")
        elif a != b:
            out[prefix[:-1]] = b

    for section in sorted(set(plain) | set(ours)):
        if section not in ("env", "method", "seed", "num_seeds", "preset"):
            walk(plain.get(section), ours.get(section), f"{section}.")
    return out
