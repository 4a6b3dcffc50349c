"""The host-side training driver: stages, evaluations, records, checkpoints, resumption.

``train_run(config, options)`` runs a whole curriculum. Everything that computes is jitted once in
``Trainer`` (vmapped over seeds) and reused for every stage: the stage's δ goes in as traced params
(``params.replace(delay=rtmr.core.delays.fixed(d))``), so changing stage never recompiles
(``Trainer.trace_counts`` counts traces; the tests check it).

What carries over a stage boundary: the network parameters, always; Adam's moments only with
``curriculum.carry_optimizer`` (default off, as when each stage is a new Brax ``train`` call that
restores the previous stage's parameters); the RNG key continues. The environments restart with
fresh episodes at the new δ.
"""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import rtmr
from rtmr.core import delays
from rtmr.core.validation import ConfigError
from rtmr.core.vector import run_first_episodes
from rtmr.train import checkpoint as ckpt
from rtmr.train import evaluation
from rtmr.train.config import (
    EnvConfig,
    RunOptions,
    StagePlan,
    TrainConfig,
    config_diff,
    config_hash,
    final_delay,
    stage_plans,
    to_json,
    validate,
    validate_options,
)
from rtmr.train.methods import parse_method
from rtmr.train.ppo import PPO, TrainState
from rtmr.train.records import Records

#: Salt separating evaluation keys from training keys.
_EVAL_SALT = 0x5EED_E7A1
#: Episodes run together in the final evaluation.
_FINAL_CHUNK = 512


def resolve_env(env: EnvConfig) -> EnvConfig:
    """``env`` with its canonical name (refused with the registered names if unknown)."""
    from rtmr import registry

    name = registry.canonical(env.name)  # raises ConfigError listing the registered names
    return EnvConfig(name=name, plan_cost=env.plan_cost, options=dict(env.options))


def build_env(config: TrainConfig):
    """``(env, params)`` at the first stage's δ."""
    e = config.env
    return rtmr.make(e.name, delay=config.curriculum.stages[0].delay, plan_cost=e.plan_cost, **e.options)


def with_delay(params: Any, delay: int) -> Any:
    return params.replace(delay=delays.fixed(delay))


class Trainer:
    """Jitted, seed-vmapped training functions for one config."""

    def __init__(self, config: TrainConfig):
        self.config = validate(config)
        self.method = parse_method(config.method)
        self.env, self.base_params = build_env(config)
        self.method_code = self.method.code()  # an argument, not a constant: one program for all methods
        self.ppo = PPO(self.env, config)
        self.trace_counts = {"init": 0, "iteration": 0, "start_stage": 0, "evaluate": 0}
        seeds = config.seed + np.arange(config.num_seeds)
        self.keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])  # [S, 2]
        self.eval_roots = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(int(s)), _EVAL_SALT) for s in seeds])
        self.eval_steps = evaluation.episode_limit(self.base_params, config.eval.max_steps)

        def counted(name, fn):
            @functools.wraps(fn)
            def wrapper(*args):
                self.trace_counts[name] += 1  # runs once per trace, not per call
                return fn(*args)

            return wrapper

        ppo = self.ppo
        carry = config.curriculum.carry_optimizer
        self._init = jax.jit(counted("init", jax.vmap(ppo.init, in_axes=(0, None))))
        self._iteration = jax.jit(counted("iteration", jax.vmap(ppo.iteration, in_axes=(0, None, None))))
        self._start_stage = jax.jit(
            counted("start_stage", jax.vmap(lambda s, p: ppo.start_stage(s, p, carry), in_axes=(0, None)))
        )
        self._evaluate = {}

    def init(self) -> TrainState:
        return self._init(self.keys, self.base_params)

    def state_shapes(self) -> TrainState:
        return jax.eval_shape(self._init, self.keys, self.base_params)

    def iteration(self, state: TrainState, delay: int):
        return self._iteration(state, with_delay(self.base_params, delay), self.method_code)

    def start_stage(self, state: TrainState, delay: int) -> TrainState:
        return self._start_stage(state, with_delay(self.base_params, delay))

    def evaluate(self, state_params: Any, delay: int, tag: int, episodes: int,
                 deterministic: bool | None = None) -> dict[str, np.ndarray]:
        """Per-seed means [S] of ``episodes`` episodes at ``delay`` (deterministic: the config's
        choice unless given)."""
        chunk = min(episodes, _FINAL_CHUNK)
        deterministic = self.config.eval.deterministic if deterministic is None else deterministic
        if (chunk, deterministic) not in self._evaluate:
            ppo = self.ppo

            def one_seed(params, key, env_params, method):
                act = lambda k, s, o: ppo.act(params, k, s, o, deterministic, method)  # noqa: E731
                return run_first_episodes(ppo.env, act, key, env_params, chunk, self.eval_steps)

            fn = jax.vmap(one_seed, in_axes=(0, 0, None, None))
            self._evaluate[chunk, deterministic] = jax.jit(counted_eval(self.trace_counts, fn))
        env_params = with_delay(self.base_params, delay)
        parts = []
        for i in range(-(-episodes // chunk)):
            keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.fold_in(r, tag), i))(self.eval_roots)
            parts.append(jax.device_get(self._evaluate[chunk, deterministic](state_params, keys, env_params,
                                                                             self.method_code)))
        per_episode = {k: np.concatenate([p[k] for p in parts], axis=1)[:, :episodes] for k in parts[0]}
        out = {k: v.astype(np.float64).mean(axis=1) for k, v in per_episode.items() if k != "done"}
        out["finished"] = per_episode["done"].astype(np.float64).mean(axis=1)
        return out


def counted_eval(counts: dict[str, int], fn):
    def wrapper(*args):
        counts["evaluate"] += 1
        return fn(*args)

    return wrapper


# --- the run folder ----------------------------------------------------------------------------


def _prepare_folder(config: TrainConfig, options: RunOptions) -> dict[str, Any] | None:
    """Check the run folder; returns the checkpoint to resume from (decoded) or None for a new run.

    Nothing in the folder is changed when a run is refused.
    """
    out = Path(options.out)
    digest = config_hash(config)
    config_path = out / "config.json"
    if not options.resume:
        if out.exists() and any(out.iterdir()):
            raise ConfigError(
                f"out={str(out)!r} is not allowed: the folder already holds a run; pass --resume to continue it "
                "or choose another --out"
            )
        return None
    if not config_path.is_file():
        raise ConfigError(f"resume=True is not allowed: {out} has no config.json, so there is no run to resume")
    saved = json.loads(config_path.read_text())
    if saved.get("config_hash") != digest:
        diff = config_diff(saved.get("config", {}), to_json(config))
        detail = "; ".join(d for d in diff if not d.startswith("preset:")) or "(hash differs)"
        raise ConfigError(f"cannot resume {out} with a different configuration: {detail}")
    found = ckpt.list_checkpoints(out / "checkpoints")
    if not found:
        raise ConfigError(f"resume=True is not allowed: {out / 'checkpoints'} holds no checkpoint yet")
    data = ckpt.read(found[-1].path)  # CheckpointError if corrupt: refuse rather than silently go back
    if data["config_hash"] != digest:
        raise ckpt.CheckpointError(f"checkpoint {found[-1].path} belongs to another configuration (config hash differs)")
    data["path"] = str(found[-1].path)
    return data


def _write_config(config: TrainConfig, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    body = {
        "config_hash": config_hash(config),
        "config": to_json(config),
        "versions": {"rtmr": rtmr.__version__, "jax": jax.__version__},
        "steps_per_iteration": config.steps_per_iteration,
        "stages": [
            {"delay": p.delay, "iterations": p.iterations, "steps": p.iterations * config.steps_per_iteration}
            for p in stage_plans(config)
        ],
    }
    ckpt.atomic_write(out / "config.json", (json.dumps(body, indent=2) + "\n").encode())


def _per_seed(metrics: dict[str, Any]) -> list[dict[str, float]]:
    host = jax.device_get(metrics)
    num = len(next(iter(host.values())))
    return [{k: float(np.asarray(v)[i]) for k, v in host.items()} for i in range(num)]


def _mean(rows: list[dict[str, float]]) -> dict[str, float]:
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


# --- the run -----------------------------------------------------------------------------------


def train_run(config: TrainConfig, options: RunOptions = RunOptions()) -> dict[str, Any]:
    """Train ``config`` into ``options.out``; returns the final evaluation (or the last metrics).

    Raises:
        ConfigError: a bad setting, a run folder that holds another run, or a refused resumption
            (different config, corrupt or missing checkpoint); nothing is written then.
    """
    from rtmr.train.progress import Progress

    config = validate(config)
    options = validate_options(options)
    out = Path(options.out)
    resume = _prepare_folder(config, options)
    trainer = Trainer(config)
    plans = stage_plans(config)
    spi = config.steps_per_iteration
    total_steps = sum(p.iterations for p in plans) * spi

    if resume is None:
        state = trainer.init()
        position = (0, 0)  # (stage, iterations done in it)
        train_seconds = 0.0
        _write_config(config, out)
    else:
        state = ckpt.restore(trainer.state_shapes(), resume)
        meta = resume["meta"]
        position = (int(meta["stage"]), int(meta["stage_iteration"]))
        train_seconds = float(meta.get("train_seconds", 0.0))
    done_steps = (sum(p.iterations for p in plans[: position[0]]) + position[1]) * spi
    records = Records(out, [config.seed + i for i in range(config.num_seeds)], options.tensorboard, resume_step=done_steps if resume else None)
    progress = Progress(total_steps, done_steps, options.progress)
    if records.tb_missing:
        progress.log("tensorboardX is not installed: no TensorBoard event files (pip install tensorboardX)")
    if resume is not None:
        progress.log(f"resuming {out} from {resume['path']} at {done_steps:,} steps")
    digest = config_hash(config)
    ckpt_dir = out / "checkpoints"
    seeds = [config.seed + i for i in range(config.num_seeds)]
    last_save = time.monotonic()
    latest: list[dict[str, float]] = []
    compiling = True  # the first iteration's time includes compilation

    def base(stage: StagePlan, steps: int, seed: int) -> dict[str, Any]:
        return {"step": steps, "stage": stage.index, "delay": stage.delay, "seed": seed}

    def save(stage: StagePlan, k: int, stage_end: int | None) -> Path:
        meta = {
            "stage": stage.index,
            "stage_iteration": k,
            "env_steps": steps_now(stage, k),
            "iteration": int(sum(p.iterations for p in plans[: stage.index]) + k),
            "train_seconds": train_seconds,
            "config": to_json(config),
            "num_actions": trainer.env.num_actions,
            "method": config.method,
        }
        path = ckpt.save(ckpt_dir, state, meta, digest, stage_end)
        ckpt.prune(ckpt_dir, options.keep_checkpoints)
        return path

    def steps_now(stage: StagePlan, k: int) -> int:
        return (sum(p.iterations for p in plans[: stage.index]) + k) * spi

    def run_eval(stage: StagePlan, k: int) -> None:
        steps = steps_now(stage, k)
        tag = stage.index * 100_000 + k
        result = trainer.evaluate(state.params, stage.delay, tag, config.eval.num_eval_envs)
        rows = [{f"eval/{m}": float(v[i]) for m, v in result.items()} for i in range(config.num_seeds)]
        for seed, row in zip(seeds, rows):
            records.write({"kind": "eval", **base(stage, steps, seed), **row})
        mean = _mean(rows)
        progress.log(
            f"eval @ {steps:,} steps (δ={stage.delay}): "
            + ", ".join(f"{k.split('/')[1]} {v:.3f}" for k, v in mean.items() if k.split("/")[1] in _SHOWN)
        )

    try:
        stage_index, k0 = position
        if k0 >= plans[stage_index].iterations:  # resumed at a stage end
            stage_index, k0 = stage_index + 1, 0
        for stage in plans[stage_index:]:
            label = f"stage {stage.index + 1}/{len(plans)} δ={stage.delay}"
            if k0 == 0:
                if stage.index > 0:  # stage 0 starts from init, already at its δ
                    state = trainer.start_stage(state, stage.delay)
                steps = steps_now(stage, 0)
                progress.log(
                    f"{label}: {stage.iterations} iterations = {stage.iterations * spi:,} steps "
                    f"(from {steps:,})"
                )
                for seed in seeds:
                    records.write({"kind": "stage", **base(stage, steps, seed), "event": "start"})
                if stage.initial_eval:
                    run_eval(stage, 0)
            for k in range(k0, stage.iterations):
                t0 = time.monotonic()
                state, metrics = trainer.iteration(state, stage.delay)
                rows = _per_seed(metrics)
                elapsed = time.monotonic() - t0
                train_seconds += elapsed
                steps = steps_now(stage, k + 1)
                sps = spi * config.num_seeds / elapsed
                for seed, row in zip(seeds, rows):
                    records.write({"kind": "train", **base(stage, steps, seed), "time": train_seconds, "sps": sps, **row})
                latest = rows
                progress.update(steps, label, _mean(rows), None if compiling else sps)
                compiling = False
                if (k + 1) % stage.iterations_per_epoch == 0:
                    run_eval(stage, k + 1)
                if k + 1 == stage.iterations:
                    path = save(stage, k + 1, stage.index)
                    for seed in seeds:
                        records.write({"kind": "stage", **base(stage, steps, seed), "event": "end"})
                    progress.log(f"{label} done at {steps:,} steps; checkpoint {path.name}")
                    last_save = time.monotonic()
                elif options.checkpoint_every_s == 0 or time.monotonic() - last_save >= options.checkpoint_every_s:
                    save(stage, k + 1, None)
                    last_save = time.monotonic()
            k0 = 0
        result: dict[str, Any] = {"train": _mean(latest) if latest else {}}
        if options.final_eval:
            result = final_evaluation(trainer, state, config, out, records, progress, total_steps)
        return result
    finally:
        progress.close()
        records.close()


_SHOWN = ("success", "collision", "timeout", "length", "plans_requested", "return")


def final_evaluation(trainer: Trainer, state: TrainState, config: TrainConfig, out: Path, records: Records,
                     progress: Any, steps: int) -> dict[str, Any]:
    """Evaluation at the final δ, in the configured mode (deterministic by default), plus the
    sampled policy for comparison; writes ``final_eval.json``."""
    delay = final_delay(config)
    episodes = config.eval.final_episodes
    seeds = [config.seed + i for i in range(config.num_seeds)]
    mode = config.eval.deterministic
    summary: dict[str, Any] = {
        "env": config.env.name,
        "method": config.method,
        "delay": delay,
        "episodes_per_seed": episodes,
        "deterministic": mode,
        "env_steps": steps,
    }
    for label, deterministic in (("", mode), ("sampled" if mode else "deterministic", not mode)):
        progress.log(f"final evaluation{' (' + label + ')' if label else ''}: {episodes} episodes per seed at δ={delay}")
        result = trainer.evaluate(state.params, delay, 10**9, episodes, deterministic)
        per_seed = [{"seed": s, **{m: float(v[i]) for m, v in result.items()}} for i, s in enumerate(seeds)]
        mean = {m: float(np.mean([r[m] for r in per_seed])) for m in result}
        if label:
            summary[label] = {"seeds": per_seed, "mean": mean}
        else:
            summary["seeds"], summary["mean"] = per_seed, mean
            for row in per_seed:
                records.write({"kind": "final", "step": steps, "delay": delay, **row})
        progress.log("final" + (f" ({label})" if label else "") + ": "
                     + ", ".join(f"{k} {mean[k]:.3f}" for k in _SHOWN if k in mean))
    ckpt.atomic_write(out / "final_eval.json", (json.dumps(summary, indent=2) + "\n").encode())
    return summary
