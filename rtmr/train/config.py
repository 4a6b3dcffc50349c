"""Training configuration: nested frozen dataclasses, one docstring per field.

``TrainConfig`` is everything that decides what a run computes; its JSON form is written to the run
folder and its hash goes into every checkpoint, so a run can only be resumed with the settings it
was started with. ``RunOptions`` is how a run is driven (where it writes, how often it saves, what
it shows); it can change between an interrupted run and its resumption.

The PPO fields keep Brax's names and meanings (``brax.training.agents.ppo.train``), so the paper's
Table 3 maps onto them one to one (``docs/training.md``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

from rtmr.core.validation import ConfigError, require


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Which environment to train on (``rtmr.make``)."""

    name: str = "Warehouse-v0"
    """Registered environment name (``rtmr.names()``)."""
    plan_cost: float = 0.01
    """r^p, the reward charged for every plan request."""
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    """Further ``rtmr.make`` overrides (static settings such as ``view_size``, tunable ones such as
    ``horizon``)."""


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters under Brax's names and meanings; defaults are the paper's Table 3 and,
    where Table 3 is silent, Brax's defaults."""

    num_envs: int = 512
    """Environments stepped in parallel (Brax ``num_envs``)."""
    learning_rate: float = 3e-4
    """Adam step size (Brax ``learning_rate``)."""
    discounting: float = 0.99
    """γ (Brax ``discounting``)."""
    entropy_cost: float = 0.0
    """Weight of the entropy bonus (Brax ``entropy_cost``)."""
    unroll_length: int = 32
    """Steps per collected sequence (Brax ``unroll_length``)."""
    batch_size: int = 256
    """Sequences per minibatch (Brax ``batch_size``). One iteration collects
    ``batch_size * num_minibatches`` sequences: ``batch_size * num_minibatches / num_envs``
    sequential unrolls of all environments."""
    num_minibatches: int = 8
    """Minibatches per pass over the collected data (Brax ``num_minibatches``)."""
    num_updates_per_batch: int = 4
    """Passes over the collected data, reshuffled each time (Brax ``num_updates_per_batch``)."""
    clipping_epsilon: float = 0.2
    """PPO ratio clip ε (Brax ``clipping_epsilon``)."""
    gae_lambda: float = 0.95
    """GAE λ (Brax default)."""
    normalize_advantage: bool = True
    """Normalise advantages per minibatch (Brax default)."""
    vf_loss_coefficient: float = 0.5
    """Value loss weight; the loss is ``0.5 * vf_loss_coefficient * mean((vs - v)^2)`` (Brax default)."""
    reward_scaling: float = 1.0
    """Rewards are multiplied by this in the loss (Brax default)."""
    max_grad_norm: float | None = None
    """Global gradient norm clip; None is no clipping (Brax default)."""


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """The actor-critic network (``rtmr.train.networks``)."""

    conv: tuple[tuple[int, int, int], ...] = ((16, 4, 4), (32, 3, 2))
    """Convolutions as (features, kernel, stride), applied in order to the image."""
    hidden: int = 128
    """Width of the dense layer after the convolutions (the scalars join here)."""
    shared: bool = True
    """One torso for the policy and value heads; False gives each head its own copy."""


@dataclasses.dataclass(frozen=True)
class Stage:
    """One curriculum stage: train at a fixed delay for a number of steps."""

    delay: int
    """δ in environment steps."""
    steps: int
    """Environment steps to train for (rounded up to whole iterations, as Brax does)."""


PAPER_STAGES = (Stage(2, 10_000_000), Stage(10, 10_000_000), Stage(20, 30_000_000))


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    """The delay curriculum (paper, Sections 5 and 6.2)."""

    stages: tuple[Stage, ...] = PAPER_STAGES
    """Stages in order; a single stage is training without a curriculum."""
    carry_optimizer: bool = False
    """Keep Adam's moments across stage boundaries. False restarts them, as a new Brax ``train``
    call restoring the previous stage's parameters does."""


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Deterministic evaluation during and after training."""

    num_evals: int = 10
    """Evaluations per stage, Brax's meaning: one before training (when > 1) and one after each of
    ``max(num_evals - 1, 1)`` equal parts of the stage."""
    num_eval_envs: int = 128
    """Episodes per evaluation during training (Brax ``num_eval_envs``)."""
    deterministic: bool = True
    """Take the most likely action instead of sampling (Brax ``deterministic_eval``)."""
    final_episodes: int = 2048
    """Episodes of the final evaluation (the paper evaluates on 2048)."""
    final_delay: int | None = None
    """δ of the final evaluation; None is the last stage's δ (the paper's δ* = 20)."""
    max_steps: int | None = None
    """Step cap per evaluation episode; None is the environment's ``horizon``."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Everything that decides what a training run computes."""

    env: EnvConfig = EnvConfig()
    """The environment."""
    method: str = "full"
    """Which part of the joint action is learned (``rtmr.train.methods``): full, freeze, avoid,
    fixed-N or fixed-literal-N."""
    seed: int = 0
    """Seed of the first run; seed ``seed + i`` for run i of ``num_seeds``."""
    num_seeds: int = 1
    """Independent runs trained together in one compiled program (vmapped)."""
    ppo: PPOConfig = PPOConfig()
    """PPO hyperparameters."""
    network: NetworkConfig = NetworkConfig()
    """The network."""
    curriculum: CurriculumConfig = CurriculumConfig()
    """The delay curriculum."""
    eval: EvalConfig = EvalConfig()
    """Evaluation."""
    preset: str = "custom"
    """Name of the preset this config was built from (informational)."""

    @property
    def steps_per_iteration(self) -> int:
        """Environment steps one training iteration collects."""
        p = self.ppo
        return p.batch_size * p.num_minibatches * p.unroll_length

    @property
    def num_unrolls(self) -> int:
        """Sequential unrolls of all environments per iteration."""
        return self.ppo.batch_size * self.ppo.num_minibatches // self.ppo.num_envs


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """How a run is driven; may differ between a run and its resumption."""

    out: Path = Path("runs/default")
    """The run folder."""
    resume: bool = False
    """Continue the run in ``out`` from its newest checkpoint."""
    checkpoint_every_s: float = 300.0
    """Seconds between periodic checkpoints (0: after every iteration); stage ends always save."""
    keep_checkpoints: int = 3
    """Periodic checkpoints kept (stage-end ones are always kept)."""
    progress: bool = True
    """Show a progress bar."""
    tensorboard: bool = True
    """Write TensorBoard event files (needs tensorboardX)."""
    final_eval: bool = True
    """Run the final evaluation at the end."""


# --- validation ----------------------------------------------------------------------------


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def validate(config: TrainConfig) -> TrainConfig:
    """Refuse out-of-range or inconsistent settings with a message naming the field."""
    from rtmr.train.methods import parse_method

    parse_method(config.method)
    require(_int(config.seed) and config.seed >= 0, "seed", config.seed, "an integer >= 0")
    require(_int(config.num_seeds) and config.num_seeds >= 1, "num_seeds", config.num_seeds, "an integer >= 1")
    require(_num(config.env.plan_cost) and config.env.plan_cost >= 0, "plan_cost", config.env.plan_cost, "a number >= 0")
    p = config.ppo
    for name in ("num_envs", "unroll_length", "batch_size", "num_minibatches", "num_updates_per_batch"):
        value = getattr(p, name)
        require(_int(value) and value >= 1, name, value, "an integer >= 1")
    require(
        (p.batch_size * p.num_minibatches) % p.num_envs == 0,
        "num_envs",
        p.num_envs,
        f"a divisor of batch_size * num_minibatches = {p.batch_size * p.num_minibatches} (Brax's rule: an "
        "iteration is a whole number of unrolls of all environments)",
    )
    require(_num(p.learning_rate) and p.learning_rate > 0, "learning_rate", p.learning_rate, "a number > 0")
    require(_num(p.discounting) and 0 < p.discounting <= 1, "discounting", p.discounting, "a number in (0, 1]")
    require(_num(p.entropy_cost) and p.entropy_cost >= 0, "entropy_cost", p.entropy_cost, "a number >= 0")
    require(_num(p.clipping_epsilon) and p.clipping_epsilon > 0, "clipping_epsilon", p.clipping_epsilon, "a number > 0")
    require(_num(p.gae_lambda) and 0 <= p.gae_lambda <= 1, "gae_lambda", p.gae_lambda, "a number in [0, 1]")
    require(_num(p.vf_loss_coefficient) and p.vf_loss_coefficient >= 0, "vf_loss_coefficient", p.vf_loss_coefficient,
            "a number >= 0")
    require(_num(p.reward_scaling) and p.reward_scaling > 0, "reward_scaling", p.reward_scaling, "a number > 0")
    require(p.max_grad_norm is None or (_num(p.max_grad_norm) and p.max_grad_norm > 0), "max_grad_norm",
            p.max_grad_norm, "None or a number > 0")
    n = config.network
    require(len(n.conv) >= 1, "conv", n.conv, "at least one (features, kernel, stride) layer")
    for layer in n.conv:
        ok = len(layer) == 3 and all(_int(v) and v >= 1 for v in layer)
        require(ok, "conv", n.conv, "(features, kernel, stride) triples of integers >= 1")
    require(_int(n.hidden) and n.hidden >= 1, "hidden", n.hidden, "an integer >= 1")
    stages = config.curriculum.stages
    require(len(stages) >= 1, "stages", stages, "at least one (delay, steps) stage")
    for s in stages:
        require(_int(s.delay) and s.delay >= 1, "stages", stages, "stages whose delay is an integer >= 1")
        require(_int(s.steps) and s.steps >= 1, "stages", stages, "stages whose steps is an integer >= 1")
    e = config.eval
    require(_int(e.num_evals) and e.num_evals >= 1, "num_evals", e.num_evals, "an integer >= 1")
    require(_int(e.num_eval_envs) and e.num_eval_envs >= 1, "num_eval_envs", e.num_eval_envs, "an integer >= 1")
    require(_int(e.final_episodes) and e.final_episodes >= 1, "final_episodes", e.final_episodes, "an integer >= 1")
    require(e.final_delay is None or (_int(e.final_delay) and e.final_delay >= 1), "final_delay", e.final_delay,
            "None or an integer >= 1")
    require(e.max_steps is None or (_int(e.max_steps) and e.max_steps >= 1), "max_steps", e.max_steps,
            "None or an integer >= 1")
    return config


def validate_options(options: RunOptions) -> RunOptions:
    require(_num(options.checkpoint_every_s) and options.checkpoint_every_s >= 0, "checkpoint_every_s",
            options.checkpoint_every_s, "a number of seconds >= 0")
    require(_int(options.keep_checkpoints) and options.keep_checkpoints >= 1, "keep_checkpoints",
            options.keep_checkpoints, "an integer >= 1")
    return options


# --- the stage schedule --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class StagePlan:
    """A stage as it will run: whole iterations, grouped into evaluation epochs as Brax does."""

    index: int
    delay: int
    epochs: int  # max(num_evals - 1, 1)
    iterations_per_epoch: int  # ceil(steps / (epochs * steps_per_iteration))
    initial_eval: bool  # num_evals > 1: evaluate before the stage's first iteration

    @property
    def iterations(self) -> int:
        return self.epochs * self.iterations_per_epoch


def stage_plans(config: TrainConfig) -> list[StagePlan]:
    """Brax's rounding: a stage of ``steps`` runs ``epochs * ceil(steps / (epochs * per_iteration))``
    iterations, so at least ``steps`` environment steps."""
    epochs = max(config.eval.num_evals - 1, 1)
    per_iteration = config.steps_per_iteration
    return [
        StagePlan(
            index=i,
            delay=s.delay,
            epochs=epochs,
            iterations_per_epoch=-(-s.steps // (epochs * per_iteration)),
            initial_eval=config.eval.num_evals > 1,
        )
        for i, s in enumerate(config.curriculum.stages)
    ]


def final_delay(config: TrainConfig) -> int:
    return config.eval.final_delay if config.eval.final_delay is not None else config.curriculum.stages[-1].delay


# --- JSON and hashing ----------------------------------------------------------------------


def to_json(config: Any) -> Any:
    """A dataclass config as plain JSON values (tuples become lists, paths strings)."""
    if dataclasses.is_dataclass(config):
        return {f.name: to_json(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, (list, tuple)):
        return [to_json(v) for v in config]
    if isinstance(config, dict):
        return {str(k): to_json(v) for k, v in sorted(config.items())}
    if isinstance(config, Path):
        return str(config)
    return config


def from_json(data: dict[str, Any]) -> TrainConfig:
    """The inverse of ``to_json`` for ``TrainConfig``."""
    try:
        cur = data["curriculum"]
        net = data["network"]
        return TrainConfig(
            env=EnvConfig(**{**data["env"], "options": dict(data["env"].get("options", {}))}),
            method=data["method"],
            seed=data["seed"],
            num_seeds=data["num_seeds"],
            ppo=PPOConfig(**data["ppo"]),
            network=NetworkConfig(**{**net, "conv": tuple(tuple(layer) for layer in net["conv"])}),
            curriculum=CurriculumConfig(
                **{**cur, "stages": tuple(Stage(**s) for s in cur["stages"])},
            ),
            eval=EvalConfig(**data["eval"]),
            preset=data.get("preset", "custom"),
        )
    except (KeyError, TypeError) as err:
        raise ConfigError(f"the saved training config is not one this version reads: {err}") from err


def config_hash(config: TrainConfig) -> str:
    """sha256 of the canonical JSON of ``config`` (the preset name is left out: it is a label)."""
    data = to_json(config)
    data.pop("preset", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def config_diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Human-readable differences between two JSON configs: ``field: old -> new``."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            out += config_diff(old.get(k), new.get(k), f"{prefix}{k}." if prefix or k else k)
        return out
    if old != new:
        return [f"{prefix.rstrip('.')}: {old!r} -> {new!r}"]
    return []
