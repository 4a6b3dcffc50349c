"""A reproduction's runs: training one (``RunSpec``, ``train_spec``) and evaluating trained run
folders, one JSON per (run, δ, episodes), with per-episode logs.

A run folder (``rtmr train --out DIR``) holds the config and checkpoints; ``evaluate_run`` loads
its newest checkpoint, applies the run's method (freeze, avoid, fixed-N: the fixed part of the
action is part of the policy being evaluated) and runs the evaluation protocol of
``rtmr.eval.evaluate`` for each of the run's seeds.
"""

from __future__ import annotations

import os
import platform
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtmr.core import delays as delays_lib
from rtmr.core.validation import ConfigError, check_number
from rtmr.versions import NEWEST

#: The paper's environments by the name a reproduction's folders and tables use, with the version
#: that name means (the newest registered; ``env_versions`` reads an older one from ``--env``).
ENVS = NEWEST
#: Written into a reproduction's run folder when its training is complete.
TRAINED = "trained.json"


@dataclass(frozen=True)
class RunSpec:
    """One run of a reproduction: ``OUT/<env>/<method>/seed<k>/``."""

    env: str  # "warehouse" | "evade"
    method: str
    seed: int

    def folder(self, out: Path) -> Path:
        return out / self.env / self.method / f"seed{self.seed}"


def env_family(text: str) -> tuple[str, str]:
    """``(folder name, registered name)`` of a reproduction's environment: ``warehouse`` or
    ``Warehouse`` is ``("warehouse", NEWEST["warehouse"])`` (the newest), ``Warehouse-v0`` (any case)
    is ``("warehouse", "Warehouse-v0")``. ConfigError for anything but the paper's two."""
    from rtmr import registry

    family = text.strip().lower().rsplit("-v", 1)[0]
    if family not in ENVS:
        raise ConfigError(f"env={text.strip()!r} is not allowed: env must be one of {', '.join(ENVS)} "
                          f"(or a version of one, e.g. Warehouse-v0), or both")
    return family, registry.canonical(text.strip())


def env_versions(text: str) -> tuple[tuple[str, str], ...]:
    """The ``(folder name, registered name)`` pairs of a comma-separated ``--env`` that name an
    older version than ``ENVS``'s (the newest is left out, so naming it changes nothing)."""
    pairs = [env_family(t) for t in text.split(",")] if text not in ("both", "all") else []
    return tuple(sorted((family, name) for family, name in pairs if name != ENVS[family]))


@dataclass(frozen=True)
class Variant:
    """What a reproduction changes in every run's environment against the preset: r^p
    (``plan_cost``, None: the preset's), further ``rtmr.make`` settings (``options``, e.g.
    ``plan_view="ahead"``, ``collision_refund=1.0``), as sorted (name, value) pairs, and older
    environment versions than ``ENVS``'s (``versions``: sorted (folder name, registered name))."""

    plan_cost: float | None = None
    options: tuple[tuple[str, Any], ...] = ()
    versions: tuple[tuple[str, str], ...] = ()

    @classmethod
    def parse(cls, plan_cost: float | None, options: list[str] | tuple[str, ...], env: str = "both") -> "Variant":
        """From the command line's ``--plan-cost``, ``--options NAME=VALUE ...`` and ``--env``."""
        from rtmr.train.config import parse_options

        if plan_cost is not None:
            check_number("plan_cost", plan_cost, 0.0)
        return cls(plan_cost, tuple(sorted(parse_options(list(options)).items())), env_versions(env))

    def env_name(self, family: str) -> str:
        """The registered environment that runs of ``family`` (``warehouse``, ``evade``) train on."""
        return dict(self.versions).get(family, ENVS[family])

    def describe(self) -> str:
        parts = ([name for _, name in self.versions]
                 + ([f"r^p = {self.plan_cost:g}"] if self.plan_cost is not None else [])
                 + [f"{k}={v!r}" for k, v in self.options])
        return ", ".join(parts) or "the preset's environment"


def spec_config(spec: RunSpec, preset_name: str, variant: Variant = Variant(), num_seeds: int = 1):
    """The ``TrainConfig`` of ``spec``'s run: the preset for its environment, method and seed, with
    ``variant``'s environment settings."""
    import dataclasses

    from rtmr.train.presets import preset

    config = preset(preset_name, env=variant.env_name(spec.env), method=spec.method, seed=spec.seed,
                    num_seeds=num_seeds)
    env = config.env
    if variant.plan_cost is not None:
        env = dataclasses.replace(env, plan_cost=variant.plan_cost)
    if variant.options:
        env = dataclasses.replace(env, options={**env.options, **dict(variant.options)})
    return dataclasses.replace(config, env=env)


def check_folder(spec: RunSpec, out: Path, preset_name: str, variant: Variant) -> None:
    """Refuse ``spec``'s run folder under ``out`` if it holds a run of another configuration than
    the one ``spec`` asks for (e.g. the same ``--out`` with other ``--options``), before anything is
    trained or tabulated (``RunFolder.mismatch``, the check a resumed run makes)."""
    from rtmr.train.run_folder import CONFIG, RunFolder

    folder = RunFolder(spec.folder(out))
    if not (folder.path / CONFIG).is_file():
        return
    detail = folder.mismatch(spec_config(spec, preset_name, variant))
    if detail is not None:
        raise ConfigError(
            f"out={str(out)!r} is not allowed: {folder.path} holds a run of another configuration than "
            f"{preset_name} with {variant.describe()} asks for ({detail}); use another --out for another variant")


def train_spec(spec: RunSpec, folder: Path, preset_name: str, progress: bool, num_seeds: int = 1,
               variant: Variant = Variant()) -> None:
    """Train (or resume) ``spec``'s run, or with ``num_seeds`` the block of seeds from ``spec.seed``."""
    from rtmr.io import write_json
    from rtmr.train import checkpoint as ckpt
    from rtmr.train.config import RunOptions
    from rtmr.train.loop import train_run

    config = spec_config(spec, preset_name, variant, num_seeds)
    resume = (folder / "config.json").exists()
    if resume and not ckpt.list_checkpoints(folder / "checkpoints"):
        # Interrupted before its first checkpoint: nothing to resume; keep the logs aside.
        aside = folder.with_name(f"{folder.name}.incomplete-{int(time.time())}")
        shutil.move(str(folder), aside)
        print(f"  {folder} had no checkpoint yet; moved it to {aside.name} and started again")
        resume = False
    t0 = time.monotonic()
    train_run(config, RunOptions(out=folder, resume=resume, final_eval=False, progress=progress, tensorboard=False))
    marker = {"seconds_this_session": time.monotonic() - t0, "preset": preset_name}
    write_json(folder / TRAINED, marker, indent=None)


def parse_delay(text: str | int) -> delays_lib.DelayDistribution:
    """``"20"`` fixed, ``"uniform:10:30"``, or ``"categorical:2=0.5,20=0.5"`` -> a distribution."""
    text = str(text).strip()
    try:
        if text.isdigit():
            return delays_lib.fixed(int(text))
        kind, _, rest = text.partition(":")
        if kind == "uniform":
            low, high = rest.split(":")
            return delays_lib.uniform(int(low), int(high))
        if kind == "categorical":
            pairs = [p.split("=") for p in rest.split(",")]
            return delays_lib.categorical([int(v) for v, _ in pairs], [float(w) for _, w in pairs])
    except ValueError as err:
        if isinstance(err, ConfigError):
            raise
    raise ConfigError(
        f"delay={text!r} is not allowed: delay must be an integer >= 1, 'uniform:LOW:HIGH' or "
        "'categorical:D1=W1,D2=W2,...'"
    )


def machine() -> str:
    import jax

    return f"{platform.machine()} {platform.system()}, {os.cpu_count()} cores, JAX {jax.__version__} on {jax.devices()[0].platform}"


def evaluation_path(run_dir: Path, delay: str, episodes: int, deterministic: bool = True) -> Path:
    """Where ``evaluate_run`` writes: one file per (δ, episodes, mode); sampled ones end ``_sampled``."""
    safe = str(delay).replace(":", "-").replace(",", "_").replace("=", "p")
    mode = "" if deterministic else "_sampled"
    return Path(run_dir) / f"evaluation_delay{safe}_episodes{episodes}{mode}.json"


def _evaluated(run_dir: Path, delay: str, episodes: int, deterministic: bool) -> list[dict]:
    """The per-seed entries of the run's evaluation file at (δ, episodes, mode); [] when there is none."""
    import json

    path = evaluation_path(run_dir, delay, episodes, deterministic)
    return json.loads(path.read_text())["seeds"] if path.exists() else []


def evaluated_seeds(run_dir: Path, delay: str, episodes: int, deterministic: bool = True) -> dict[int, dict]:
    """{seed: summary} of the run's evaluation at (δ, episodes, mode), in the file's order; {} when
    it has not been evaluated so (yet)."""
    return {int(s["seed"]): s["summary"] for s in _evaluated(run_dir, delay, episodes, deterministic)}


def evaluated_episodes(run_dir: Path, delay: str, episodes: int, deterministic: bool = True) -> dict[int, dict]:
    """{seed: {episode metric: [value per episode]}} of the same evaluation (``success``,
    ``plans_requested``, ...; {} for a seed whose file kept no per-episode outcomes)."""
    return {int(s["seed"]): s.get("episodes", {}) for s in _evaluated(run_dir, delay, episodes, deterministic)}


def evaluate_run(
    run_dir: str | Path,
    episodes: int = 2048,
    delay: str | int = "20",
    batch: int = 512,
    deterministic: bool = True,
    out: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Evaluate every seed of a run folder; writes and returns the JSON result.

    Returns:
        {"run", "env", "method", "delay", "episodes", "deterministic", "machine",
         "seeds": [{"seed", "summary", "episodes": {metric: [per episode]}}], "mean": {...}}
    """
    import numpy as np

    from rtmr.eval.evaluate import evaluate
    from rtmr.io import write_json
    from rtmr.train.policy import load_config, load_policy, make_act, make_env

    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise ConfigError(f"run_dir={str(run_dir)!r} is not allowed: no such folder")
    distribution = parse_delay(delay)
    config = load_config(run_dir)
    env, params = make_env(config)
    params = params.replace(delay=distribution)
    seeds = []
    for index in range(config.num_seeds):
        loaded = load_policy(run_dir, seed_index=index)
        act = make_act(loaded, deterministic=deterministic)
        def report(done, total, index=index):
            print(f"  evaluating {run_dir} seed {config.seed + index}: {done}/{total} episodes", flush=True)

        result = evaluate(env, params, act, episodes=episodes, batch=batch, progress=report if progress else None)
        seeds.append({"seed": config.seed + index, "summary": result["summary"], "episodes": result["episodes"]})
    keys = seeds[0]["summary"].keys()
    body = {
        "run": str(run_dir),
        "env": config.env.name,
        "method": config.method,
        "preset": config.preset,
        "delay": distribution.describe(),
        "episodes": episodes,
        "deterministic": deterministic,
        "machine": machine(),
        "seeds": seeds,
        "mean": {k: float(np.mean([s["summary"][k] for s in seeds])) for k in keys},
    }
    path = Path(out) if out is not None else evaluation_path(run_dir, str(delay), episodes, deterministic)
    write_json(path, body, indent=None)
    return body
