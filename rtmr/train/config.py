"""Training configuration: nested frozen dataclasses, one docstring and one check per field.

``TrainConfig`` is everything that decides what a run computes; its JSON form is written to the run
folder and its hash goes into every checkpoint, so a run can only be resumed with the settings it
was started with. ``RunOptions`` is how a run is driven (where it writes, how often it saves, what
it shows); it can change between an interrupted run and its resumption.

Each dataclass refuses a bad value when it is built (``__post_init__``), with a ``ConfigError``
naming the field. The command line is these dataclasses, read by tyro (``rtmr.train.commands``):
flag names are field names. The PPO fields keep Brax's names and meanings
(``brax.training.agents.ppo.train``), so the paper's Table 3 maps onto them one to one
(``docs/training.md``).
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import types
import typing
from pathlib import Path
from typing import Annotated, Any

import tyro

from rtmr.core.validation import ConfigError, check_int, check_number, is_int, require
from rtmr.train.curriculum import CurriculumConfig, StageSchedule, schedule
from rtmr.versions import NEWEST


#: A field's metadata for a setting added after runs were saved: ``to_json`` leaves it out while it
#: holds its default, so those runs' hashes (in their checkpoints) still match and they resume.
ADDED = {"added": True}


def parse_options(items: list[str]) -> dict[str, Any]:
    """``["horizon=200", "view_size=16"]`` -> {name: value} (values read as Python literals)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"options={item!r} is not allowed: env options must be NAME=VALUE")
        try:
            out[name.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            out[name.strip()] = value.strip()
    return out


#: ``dict[str, Any]`` on the command line: ``--options horizon=200 view_size=16``.
EnvOptions = Annotated[
    dict[str, Any],
    tyro.constructors.PrimitiveConstructorSpec(
        nargs="*",
        metavar="NAME=VALUE",
        instance_from_str=parse_options,
        is_instance=lambda x: isinstance(x, dict),
        str_from_instance=lambda d: [f"{k}={v!r}" for k, v in d.items()],
    ),
]


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Which environment to train on (``rtmr.make``)."""

    name: Annotated[str, tyro.conf.arg(name="env")] = NEWEST["warehouse"]
    """Environment: warehouse, evade, toymaze or any registered name (``rtmr.names()``)."""
    plan_cost: float = 0.01
    """r^p, the reward charged for every plan request."""
    options: EnvOptions = dataclasses.field(default_factory=dict)
    """Further ``rtmr.make`` settings as NAME=VALUE (static ones such as ``view_size``, tunable
    ones such as ``horizon``)."""

    def __post_init__(self):
        require(isinstance(self.name, str) and bool(self.name), "env", self.name, "a registered environment name")
        check_number("plan_cost", self.plan_cost, 0.0)
        require(isinstance(self.options, dict), "options", self.options, "a dict of NAME: VALUE settings")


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
    update_chunk: int | None = None
    """Not a hyperparameter: sequences per chunk when computing a minibatch's gradient
    (``rtmr.train.ppo.ppo_loss_and_grad``). The same loss and gradient up to float summation order;
    smaller chunks keep the activations in cache, but on the 2-core CPU the whole update measured
    0.96× with chunks of 16 (``docs/performance.md``). None (or >= ``batch_size``) is one pass."""

    def __post_init__(self):
        for name in ("num_envs", "unroll_length", "batch_size", "num_minibatches", "num_updates_per_batch"):
            check_int(name, getattr(self, name), 1)
        require(
            (self.batch_size * self.num_minibatches) % self.num_envs == 0,
            "num_envs",
            self.num_envs,
            f"a divisor of batch_size * num_minibatches = {self.batch_size * self.num_minibatches} (Brax's rule: "
            "an iteration is a whole number of unrolls of all environments)",
        )
        check_number("learning_rate", self.learning_rate, 0.0, low_open=True)
        check_number("discounting", self.discounting, 0.0, 1.0, low_open=True)
        check_number("entropy_cost", self.entropy_cost, 0.0)
        check_number("clipping_epsilon", self.clipping_epsilon, 0.0, low_open=True)
        check_number("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_number("vf_loss_coefficient", self.vf_loss_coefficient, 0.0)
        check_number("reward_scaling", self.reward_scaling, 0.0, low_open=True)
        if self.max_grad_norm is not None:
            check_number("max_grad_norm", self.max_grad_norm, 0.0, low_open=True)
        if self.update_chunk is not None:
            check_int("update_chunk", self.update_chunk, 1)
            require(
                self.batch_size % self.update_chunk == 0 or self.update_chunk >= self.batch_size,
                "update_chunk",
                self.update_chunk,
                f"a divisor of batch_size = {self.batch_size} (or >= it, one pass)",
            )


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """The actor-critic network (``rtmr.train.networks``)."""

    conv: tuple[tuple[int, int, int], ...] = ((16, 4, 4), (32, 3, 2))
    """Convolutions as (features, kernel, stride), applied in order to the image."""
    hidden: int = 128
    """Width of the dense layer after the convolutions (the scalars join here)."""
    shared: bool = True
    """One torso for the policy and value heads; False gives each head its own copy."""
    initial_plan_probability: float | None = dataclasses.field(default=None, metadata=ADDED)
    """The untrained policy's probability of a request in a step, set by the policy head's bias
    (``rtmr.train.networks``); None is the plain initialisation, near-uniform over the joint
    actions, so about 0.5. It acts only where the plan bit is learned (Freeze, Avoid, ``full``)."""

    def __post_init__(self):
        if self.initial_plan_probability is not None:
            check_number("initial_plan_probability", self.initial_plan_probability, 0.0, 1.0,
                         low_open=True, high_open=True)
        require(len(self.conv) >= 1, "conv", self.conv, "at least one (features, kernel, stride) layer")
        for layer in self.conv:
            ok = len(layer) == 3 and all(is_int(v) and v >= 1 for v in layer)
            require(ok, "conv", self.conv, "(features, kernel, stride) triples of integers >= 1")
        check_int("hidden", self.hidden, 1)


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

    def __post_init__(self):
        check_int("num_evals", self.num_evals, 1)
        check_int("num_eval_envs", self.num_eval_envs, 1)
        check_int("final_episodes", self.final_episodes, 1)
        if self.final_delay is not None:
            check_int("final_delay", self.final_delay, 1)
        if self.max_steps is not None:
            check_int("max_steps", self.max_steps, 1)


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
    preset: tyro.conf.Suppress[str] = "custom"
    """Name of the preset this config was built from (informational)."""

    def __post_init__(self):
        from rtmr.train.methods import parse_method

        parse_method(self.method)
        check_int("seed", self.seed, 0)
        check_int("num_seeds", self.num_seeds, 1)

    @property
    def steps_per_iteration(self) -> int:
        """Environment steps one training iteration collects."""
        p = self.ppo
        return p.batch_size * p.num_minibatches * p.unroll_length

    @property
    def num_unrolls(self) -> int:
        """Sequential unrolls of all environments per iteration."""
        return self.ppo.batch_size * self.ppo.num_minibatches // self.ppo.num_envs

    @property
    def seeds(self) -> list[int]:
        """The seed of each of the ``num_seeds`` runs."""
        return [self.seed + i for i in range(self.num_seeds)]

    @property
    def schedule(self) -> list[StageSchedule]:
        """How each stage runs (``rtmr.train.curriculum.schedule``)."""
        return schedule(self.curriculum.stages, self.eval.num_evals, self.steps_per_iteration)

    @property
    def final_delay(self) -> int | str:
        """δ of the final evaluation: ``eval.final_delay``, else the last stage's (a distribution's
        text where that stage draws δ)."""
        return self.eval.final_delay if self.eval.final_delay is not None else self.curriculum.stages[-1].delay


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """How a run is driven; may differ between a run and its resumption."""

    out: Path | None = None
    """The run folder (``rtmr train``'s default: runs/<env>-<method>-<preset>-s<seed>)."""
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

    def __post_init__(self):
        check_number("checkpoint_every_s", self.checkpoint_every_s, 0.0)
        check_int("keep_checkpoints", self.keep_checkpoints, 1)


# --- JSON and hashing ----------------------------------------------------------------------


def to_json(config: Any) -> Any:
    """A dataclass config as plain JSON values (tuples become lists, paths strings). A field
    added after runs were saved (``ADDED``) is left out while it holds its default, so the JSON and
    hash of every config that does not use it are those it had before it existed."""
    if dataclasses.is_dataclass(config):
        return {f.name: to_json(getattr(config, f.name)) for f in dataclasses.fields(config)
                if not (f.metadata.get("added") and getattr(config, f.name) == f.default)}
    if isinstance(config, (list, tuple)):
        return [to_json(v) for v in config]
    if isinstance(config, dict):
        return {str(k): to_json(v) for k, v in sorted(config.items())}
    if isinstance(config, Path):
        return str(config)
    return config


def _from_json(kind: Any, value: Any, where: str) -> Any:
    """``value`` (plain JSON) as an instance of the type ``kind``, led by the type hints."""
    origin = typing.get_origin(kind)
    if origin is Annotated:
        return _from_json(typing.get_args(kind)[0], value, where)
    if dataclasses.is_dataclass(kind):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected an object, found {value!r}")
        hints = typing.get_type_hints(kind, include_extras=True)
        names = {f.name for f in dataclasses.fields(kind)}
        unknown = sorted(set(value) - names)
        if unknown:
            raise ConfigError(f"{where}: unknown field(s) {', '.join(unknown)}")
        return kind(**{k: _from_json(hints[k], v, f"{where}.{k}") for k, v in value.items()})
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        inner = [a for a in typing.get_args(kind) if a is not type(None)]
        if len(inner) > 1:  # e.g. int | str: plain JSON already holds the right one
            return value
        return _from_json(inner[0], value, where)
    if origin is tuple:
        args = typing.get_args(kind)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_from_json(args[0], v, where) for v in value)
        return tuple(_from_json(a, v, where) for a, v in zip(args, value))
    if origin is dict or kind is dict:
        return dict(value)
    if kind is Path:
        return Path(value)
    return value


def from_json(data: dict[str, Any], kind: type | None = None) -> Any:
    """The inverse of ``to_json``: a ``TrainConfig`` (or ``kind``) from its JSON form.

    Raises:
        ConfigError: the JSON is not a config this version reads (names the field), or a value in it
            is refused.
    """
    try:
        return _from_json(TrainConfig if kind is None else kind, data, "config")
    except (KeyError, TypeError, ValueError, ConfigError) as err:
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
