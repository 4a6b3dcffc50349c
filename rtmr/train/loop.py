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
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.validation import ConfigError
from rtmr.core.vector import episode_limit, run_first_episodes, summary_name
from rtmr.train import checkpoint as ckpt
from rtmr.train.config import RunOptions, TrainConfig, to_json
from rtmr.train.curriculum import StageSchedule
from rtmr.train.environment import build_env, with_delay
from rtmr.train.methods import parse_method
from rtmr.train.ppo import PPO, TrainState
from rtmr.train.records import Records
from rtmr.train.run_folder import RunFolder

#: Salt separating evaluation keys from training keys.
_EVAL_SALT = 0x5EED_E7A1
#: Episodes run together in the final evaluation.
_FINAL_CHUNK = 512


class Trainer:
    """Jitted, seed-vmapped training functions for one config."""

    def __init__(self, config: TrainConfig):
        self.config = config
        self.method = parse_method(config.method)
        self.env, self.base_params = build_env(config)
        self.method_code = self.method.code()  # an argument, not a constant: one program for all methods
        self.ppo = PPO(self.env, config)
        self.trace_counts = {"init": 0, "iteration": 0, "start_stage": 0, "evaluate": 0}
        seeds = config.seed + np.arange(config.num_seeds)
        self.keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])  # [S, 2]
        self.eval_roots = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(int(s)), _EVAL_SALT) for s in seeds])
        self.eval_steps = episode_limit(self.base_params, config.eval.max_steps)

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
        return {summary_name(k): v.astype(np.float64).mean(axis=1) for k, v in per_episode.items()}


def counted_eval(counts: dict[str, int], fn):
    def wrapper(*args):
        counts["evaluate"] += 1
        return fn(*args)

    return wrapper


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

    if options.out is None:
        raise ConfigError("out=None is not allowed: out must be the run folder's path")
    out = Path(options.out)
    folder = RunFolder(out)
    resume = folder.open(config, options.resume)
    trainer = Trainer(config)
    plans = config.schedule
    spi = config.steps_per_iteration
    total_steps = sum(p.iterations for p in plans) * spi

    if resume is None:
        state = trainer.init()
        position = (0, 0)  # (stage, iterations done in it)
        train_seconds = 0.0
        folder.write_config(config)
    else:
        state = ckpt.restore(trainer.state_shapes(), resume)
        meta = resume["meta"]
        position = (int(meta["stage"]), int(meta["stage_iteration"]))
        train_seconds = float(meta.get("train_seconds", 0.0))
    done_steps = (sum(p.iterations for p in plans[: position[0]]) + position[1]) * spi
    records = folder.records(config.seeds, options.tensorboard, resume_step=done_steps if resume else None)
    progress = Progress(total_steps, done_steps, options.progress)
    if records.tb_missing:
        progress.log("tensorboardX is not installed: no TensorBoard event files (pip install tensorboardX)")
    if resume is not None:
        progress.log(f"resuming {out} from {resume['path']} at {done_steps:,} steps")
    seeds = config.seeds
    last_save = time.monotonic()
    latest: list[dict[str, float]] = []
    compiling = True  # the first iteration's time includes compilation

    def base(stage: StageSchedule, steps: int, seed: int) -> dict[str, Any]:
        return {"step": steps, "stage": stage.index, "delay": stage.delay, "seed": seed}

    def save(stage: StageSchedule, k: int, stage_end: int | None) -> Path:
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
        return folder.save(state, meta, config, stage_end, options.keep_checkpoints)

    def steps_now(stage: StageSchedule, k: int) -> int:
        return (sum(p.iterations for p in plans[: stage.index]) + k) * spi

    def run_eval(stage: StageSchedule, k: int) -> None:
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
                if (k + 1) % stage.iterations_per_period == 0:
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
            result = final_evaluation(trainer, state, config, folder, records, progress, total_steps)
        return result
    finally:
        progress.close()
        records.close()


_SHOWN = ("success_rate", "collision_rate", "timeout_rate", "mean_length", "plans_per_episode", "mean_return")


def final_evaluation(trainer: Trainer, state: TrainState, config: TrainConfig, folder: RunFolder, records: Records,
                     progress: Any, steps: int) -> dict[str, Any]:
    """Evaluation at the final δ, in the configured mode (deterministic by default), plus the
    sampled policy for comparison; writes ``final_eval.json``."""
    delay = config.final_delay
    episodes = config.eval.final_episodes
    seeds = config.seeds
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
    folder.write_final(summary)
    return summary
