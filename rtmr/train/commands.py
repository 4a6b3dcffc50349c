"""``rtmr train``: a thin mapping from command-line flags onto ``TrainConfig`` and ``RunOptions``.

The flags are a preset's config with overrides: every field of ``PPOConfig``, ``NetworkConfig``
and ``EvalConfig`` is a flag of the same name (``--num-envs``, ``--learning-rate``, ...), generated
from those dataclasses with their docstrings, and ``--total-steps``, ``--stages`` and
``--no-curriculum`` reshape the curriculum.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import sys
import textwrap
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import tyro

from rtmr.core.validation import ConfigError
from rtmr.train.config import EvalConfig, NetworkConfig, PPOConfig, Stage


def _field_docs(cls: type) -> dict[str, str]:
    """Attribute docstrings (the string literal under each field) of a dataclass."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if isinstance(nxt, ast.Expr) and isinstance(getattr(nxt, "value", None), ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def _overrides_class() -> type:
    """A dataclass with one ``X | None = None`` field per overridable config field."""
    fields = []
    for section in (PPOConfig, NetworkConfig, EvalConfig):
        hints = typing.get_type_hints(section)
        docs = _field_docs(section)
        for f in dataclasses.fields(section):
            kind = hints[f.name]
            help_text = f"{docs.get(f.name, '')} [{section.__name__}.{f.name}; default: the preset's]"
            fields.append((f.name, Annotated[kind | None, tyro.conf.arg(help=help_text)], dataclasses.field(default=None)))
    cls = dataclasses.make_dataclass("Overrides", fields, frozen=True)
    cls.__doc__ = "Hyperparameter overrides (None keeps the preset's value)."
    cls.__module__ = __name__
    return cls


Overrides = _overrides_class()
_SECTIONS = {"ppo": PPOConfig, "network": NetworkConfig, "eval": EvalConfig}


def parse_stages(text: str) -> tuple[Stage, ...]:
    """``"2:1e7,10:1e7,20:3e7"`` -> stages."""
    stages = []
    for part in text.split(","):
        try:
            delay, steps = part.split(":")
            stages.append(Stage(int(delay), int(float(steps))))
        except ValueError:
            raise ConfigError(
                f"stages={text!r} is not allowed: stages must be comma-separated DELAY:STEPS pairs, e.g. 2:1e7,10:1e7,20:3e7"
            ) from None
    return tuple(stages)


def parse_options(items: tuple[str, ...]) -> dict[str, Any]:
    """``("horizon=200", "view_size=16")`` -> {name: value} (values read as Python literals)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ConfigError(f"env_option={item!r} is not allowed: env options must be NAME=VALUE")
        try:
            out[name.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            out[name.strip()] = value.strip()
    return out


def scale_stages(stages: tuple[Stage, ...], total: int) -> tuple[Stage, ...]:
    """Stages with their steps rescaled in proportion to sum to ``total``."""
    whole = sum(s.steps for s in stages)
    return tuple(Stage(s.delay, max(1, round(total * s.steps / whole))) for s in stages)


def build_config(
    env: str,
    method: str,
    preset: str,
    seed: int,
    num_seeds: int,
    curriculum: bool,
    total_steps: int | None,
    stages: str | None,
    plan_cost: float | None,
    env_options: tuple[str, ...],
    carry_optimizer: bool | None,
    hyper: Any,
):
    """The resolved ``TrainConfig`` for the command line's values."""
    from rtmr.train.config import validate
    from rtmr.train.loop import resolve_env
    from rtmr.train.presets import preset as make_preset

    config = make_preset(preset, env=env, method=method, seed=seed, num_seeds=num_seeds)
    sections = {}
    for name, cls in _SECTIONS.items():
        given = {f.name: getattr(hyper, f.name) for f in dataclasses.fields(cls) if getattr(hyper, f.name) is not None}
        if name == "network" and "conv" in given:
            given["conv"] = tuple(tuple(layer) for layer in given["conv"])
        sections[name] = dataclasses.replace(getattr(config, name), **given)
    config = dataclasses.replace(config, **sections)
    cur = config.curriculum
    chosen = parse_stages(stages) if stages is not None else cur.stages
    if total_steps is not None:
        if not (isinstance(total_steps, int) and total_steps >= 1):
            raise ConfigError(f"total_steps={total_steps!r} is not allowed: total_steps must be an integer >= 1")
        chosen = scale_stages(chosen, total_steps)
    if not curriculum:
        chosen = (Stage(chosen[-1].delay, sum(s.steps for s in chosen)),)
    cur = dataclasses.replace(cur, stages=chosen)
    if carry_optimizer is not None:
        cur = dataclasses.replace(cur, carry_optimizer=carry_optimizer)
    env_config = dataclasses.replace(config.env, options={**config.env.options, **parse_options(env_options)})
    if plan_cost is not None:
        env_config = dataclasses.replace(env_config, plan_cost=plan_cost)
    env_config = resolve_env(env_config)
    return validate(dataclasses.replace(config, curriculum=cur, env=env_config))


def train(
    env: str = "warehouse",
    method: str = "full",
    preset: Literal["smoke", "quick", "paper"] = "quick",
    seed: int = 0,
    num_seeds: int = 1,
    out: Path | None = None,
    resume: bool = False,
    curriculum: bool = True,
    total_steps: int | None = None,
    stages: str | None = None,
    carry_optimizer: bool | None = None,
    plan_cost: float | None = None,
    env_option: tuple[str, ...] = (),
    checkpoint_every: float = 300.0,
    keep_checkpoints: int = 3,
    progress: bool = True,
    tensorboard: bool = True,
    final_eval: bool = True,
    hyper: Annotated[Overrides, tyro.conf.OmitArgPrefixes] = Overrides(),  # type: ignore[valid-type]
) -> None:
    """Train a policy with PPO and the delay curriculum; writes a run folder.

    Args:
        env: environment: warehouse, evade, toymaze (or any registered name).
        method: full, freeze, avoid, fixed-N or fixed-literal-N (N e.g. 10, 20, 40, 80).
        preset: smoke (seconds, tests), quick (minutes on a CPU), paper (Table 3 exactly).
        seed: seed of the first run.
        num_seeds: runs trained together in one compiled program, seeds seed .. seed+num_seeds-1.
        out: run folder (default runs/<env>-<method>-<preset>-s<seed>).
        resume: continue the run in --out from its newest checkpoint (same settings required).
        curriculum: train through the stages; --no-curriculum trains all steps at the last δ.
        total_steps: total environment steps; the stages are rescaled in proportion.
        stages: the curriculum as DELAY:STEPS pairs, e.g. 2:1e7,10:1e7,20:3e7.
        carry_optimizer: keep Adam's moments across stages (default: the preset's, off).
        plan_cost: r^p per plan request (default 0.01).
        env_option: environment settings NAME=VALUE passed to rtmr.make (repeatable).
        checkpoint_every: seconds between checkpoints (0: every iteration); stage ends always save.
        keep_checkpoints: periodic checkpoints kept.
        progress: show the progress bar.
        tensorboard: write TensorBoard event files (needs tensorboardX).
        final_eval: run the final deterministic evaluation.
        hyper: hyperparameter overrides.
    """
    from rtmr.train.config import RunOptions
    from rtmr.train.loop import train_run

    config = build_config(env, method, preset, seed, num_seeds, curriculum, total_steps, stages, plan_cost,
                          env_option, carry_optimizer, hyper)
    short = config.env.name.split("-")[0].lower()
    options = RunOptions(
        out=out if out is not None else Path("runs") / f"{short}-{config.method}-{preset}-s{seed}",
        resume=resume,
        checkpoint_every_s=checkpoint_every,
        keep_checkpoints=keep_checkpoints,
        progress=progress,
        tensorboard=tensorboard,
        final_eval=final_eval,
    )
    train_run(config, options)
