"""The host-side training driver: stages, evaluations, records, checkpoints, resumption.

``train_run(config, options)`` runs a whole curriculum as one short loop (iterate, evaluate, maybe
save) over a ``Run``, which keeps the host-side bookkeeping. Everything that computes is jitted once in
``Trainer`` (vmapped over seeds) and reused for every stage: the stage's δ goes in as traced params
(``params.replace(delay=rtmr.core.delays.fixed(d))``), so changing stage never recompiles
(``Trainer.trace_counts`` counts traces; the tests check it). Runs whose configs differ only in
method and seed share those programs within a process (``_Programs``), so ``rtmr reproduce`` traces
each environment's programs once, not once per run.

What carries over a stage boundary: the network parameters, always; Adam's moments only with
``curriculum.carry_optimizer`` (default off, as when each stage is a new Brax ``train`` call that
restores the previous stage's parameters); the RNG key continues. The environments restart with
fresh episodes at the new δ.
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.validation import ConfigError
from rtmr.core.vector import episode_limit, in_chunks, run_first_episodes, summary_name
from rtmr.train import checkpoint as ckpt
from rtmr.train.config import RunOptions, TrainConfig, config_hash, to_json
from rtmr.train.curriculum import StageSchedule
from rtmr.train.environment import build_env, delay_size, with_delay
from rtmr.train.methods import check_method, parse_method
from rtmr.train.ppo import PPO, TrainState
from rtmr.train.records import Records
from rtmr.train.run_folder import RunFolder
from rtmr.xla_flags import MULTI_SEED_FLAGS, multi_seed_flags_set

#: Salt separating evaluation keys from training keys.
_EVAL_SALT = 0x5EED_E7A1
#: Episodes run together in the final evaluation.
_FINAL_CHUNK = 512


class Trainer:
    """Jitted, seed-vmapped training functions for one config."""

    def __init__(self, config: TrainConfig):
        self.config = config
        if config.num_seeds > 1 and jax.default_backend() == "cpu":
            if not multi_seed_flags_set():
                warnings.warn(
                    f"num_seeds={config.num_seeds} on XLA:CPU without {' '.join(MULTI_SEED_FLAGS)} in XLA_FLAGS: "
                    "vmapped seeds can wedge XLA:CPU and hang the run (rtmr.xla_flags); set them before "
                    "importing jax, as `rtmr train` does", RuntimeWarning, stacklevel=2)
            else:
                warnings.warn(
                    f"num_seeds={config.num_seeds} on XLA:CPU: vmapped seeds can hang XLA:CPU even with "
                    f"{' '.join(MULTI_SEED_FLAGS)} (at Table 3, 2 and 4 seeds hung on a 2-core AMD EPYC; "
                    "docs/performance.md); on a CPU, seeds trained as separate processes never hung "
                    "(rtmr reproduce does so by default)", RuntimeWarning, stacklevel=2)
        self.method = parse_method(config.method)
        self.method_code = self.method.code()  # an argument, not a constant: one program for all methods
        seeds = config.seed + np.arange(config.num_seeds)
        self.keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])  # [S, 2]
        self.eval_roots = jnp.stack([jax.random.fold_in(jax.random.PRNGKey(int(s)), _EVAL_SALT) for s in seeds])
        programs = _programs(config)
        self.env, self.ppo = programs.env, programs.ppo
        self.delay_size = delay_size(config)  # every stage's δ over one shape: one program for all
        self.base_params = with_delay(programs.base_params, config.curriculum.stages[0].delay, self.delay_size)
        check_method(self.method, self.env)  # Freeze and Avoid need the environment's declarations
        self.trace_counts = programs.trace_counts
        self._init, self._iteration, self._start_stage = programs.init, programs.iteration, programs.start_stage
        self._evaluate = programs.evaluate
        self.eval_steps = episode_limit(self.base_params, config.eval.max_steps)

    def init(self) -> TrainState:
        return self._init(self.keys, self.base_params)

    def state_shapes(self) -> TrainState:
        return jax.eval_shape(self._init, self.keys, self.base_params)

    def iteration(self, state: TrainState, delay: int | str):
        return self._iteration(state, with_delay(self.base_params, delay, self.delay_size), self.method_code)

    def start_stage(self, state: TrainState, delay: int | str) -> TrainState:
        return self._start_stage(state, with_delay(self.base_params, delay, self.delay_size))

    def evaluate(self, state_params: Any, delay: int | str, tag: int, episodes: int,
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
        env_params = with_delay(self.base_params, delay, self.delay_size)
        def one_chunk(start: int, keep: int) -> dict[str, np.ndarray]:
            i = start // chunk
            keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.fold_in(r, tag), i))(self.eval_roots)
            out = jax.device_get(self._evaluate[chunk, deterministic](state_params, keys, env_params, self.method_code))
            return {k: np.asarray(v)[:, :keep] for k, v in out.items()}  # [S, keep]

        per_episode = in_chunks(episodes, chunk, one_chunk, axis=1)
        return {summary_name(k): v.astype(np.float64).mean(axis=1) for k, v in per_episode.items()}


class _Programs:
    """The jitted, seed-vmapped functions of one config, and the environment they close over.

    They depend on everything in the config but the method and the seeds, which go in as arguments
    (``MethodCode``, PRNG keys), so every ``Trainer`` of one process whose config differs only in
    those shares them (``_programs``): a reproduction's runs of one environment trace and compile
    once, not once per run. ``trace_counts`` counts traces of these functions in this process."""

    def __init__(self, config: TrainConfig):
        self.env, self.base_params = build_env(config)
        self.ppo = ppo = PPO(self.env, config)
        self.trace_counts = {"init": 0, "iteration": 0, "start_stage": 0, "evaluate": 0}

        def counted(name, fn):
            @functools.wraps(fn)
            def wrapper(*args):
                self.trace_counts[name] += 1  # runs once per trace, not per call
                return fn(*args)

            return wrapper

        carry = config.curriculum.carry_optimizer
        self.init = jax.jit(counted("init", jax.vmap(ppo.init, in_axes=(0, None))))
        self.iteration = jax.jit(counted("iteration", jax.vmap(ppo.iteration, in_axes=(0, None, None))))
        self.start_stage = jax.jit(
            counted("start_stage", jax.vmap(lambda s, p: ppo.start_stage(s, p, carry), in_axes=(0, None)))
        )
        self.evaluate: dict[tuple[int, bool], Any] = {}  # (chunk, deterministic) -> jitted, filled by Trainer


#: ``_Programs`` by the config they were built from, less its method and seed; the most recent few.
_PROGRAM_CACHE: dict[str, _Programs] = {}
_PROGRAM_CACHE_SIZE = 8


def _programs(config: TrainConfig) -> _Programs:
    """The shared ``_Programs`` of ``config`` (built on first use; see ``_Programs``)."""
    key = config_hash(dataclasses.replace(config, method="full", seed=0))
    programs = _PROGRAM_CACHE.pop(key, None) or _Programs(config)
    _PROGRAM_CACHE[key] = programs  # most recently used last
    while len(_PROGRAM_CACHE) > _PROGRAM_CACHE_SIZE:
        _PROGRAM_CACHE.pop(next(iter(_PROGRAM_CACHE)))
    return programs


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


class Run:
    """The host-side bookkeeping of one run: position, records, progress, checkpoints (the jitted
    work is the ``Trainer``'s). ``train_run`` drives it."""

    def __init__(self, config: TrainConfig, options: RunOptions):
        from rtmr.train.progress import Progress

        if options.out is None:
            raise ConfigError("out=None is not allowed: out must be the run folder's path")
        self.config, self.options = config, options
        self.folder = RunFolder(options.out)
        resume = self.folder.open(config, options.resume)  # refuses before anything is written
        self.trainer = Trainer(config)
        self.schedule = config.schedule
        self.spi = config.steps_per_iteration
        self.total_steps = sum(s.iterations for s in self.schedule) * self.spi
        if resume is None:
            self.state = self.trainer.init()
            self.position = (0, 0)  # (stage, iterations done in it)
            self.train_seconds = 0.0
            self.folder.write_config(config)
        else:
            self.state = ckpt.restore(self.trainer.state_shapes(), resume)
            meta = resume["meta"]
            self.position = (int(meta["stage"]), int(meta["stage_iteration"]))
            self.train_seconds = float(meta.get("train_seconds", 0.0))
        done = self.steps(self.schedule[self.position[0]], self.position[1])
        self.records = self.folder.records(config.seeds, options.tensorboard, resume_step=done if resume else None,
                                           resume_count=resume["meta"].get("records") if resume else None)
        self.progress = Progress(self.total_steps, done, options.progress)
        if self.records.tb_missing:
            self.progress.log("tensorboardX is not installed: no TensorBoard event files (pip install tensorboardX)")
        if resume is not None:
            self.progress.log(f"resuming {self.folder.path} from {resume['path']} at {done:,} steps")
        self.last_save = time.monotonic()
        self.latest: list[dict[str, float]] = []
        self.compiling = True  # the first iteration's time includes compilation

    def remaining(self) -> list[tuple[StageSchedule, int]]:
        """(stage, first iteration to run in it) from the current position on."""
        index, k0 = self.position
        if k0 >= self.schedule[index].iterations:  # resumed at a stage end
            index, k0 = index + 1, 0
        return [(stage, k0 if stage.index == index else 0) for stage in self.schedule[index:]]

    def steps(self, stage: StageSchedule, k: int) -> int:
        """Environment steps trained once ``k`` iterations of ``stage`` are done."""
        return (sum(s.iterations for s in self.schedule[: stage.index]) + k) * self.spi

    def label(self, stage: StageSchedule) -> str:
        return f"stage {stage.index + 1}/{len(self.schedule)} δ={stage.delay}"

    def write(self, kind: str, stage: StageSchedule, k: int, rows: list[dict[str, Any]]) -> None:
        """One record per seed."""
        for seed, row in zip(self.config.seeds, rows):
            self.records.write({"kind": kind, "step": self.steps(stage, k), "stage": stage.index,
                                "delay": stage.delay, "seed": seed, **row})

    def start_stage(self, stage: StageSchedule) -> None:
        if stage.index > 0:  # stage 0 starts from init, already at its δ
            self.state = self.trainer.start_stage(self.state, stage.delay)
        self.progress.log(f"{self.label(stage)}: {stage.iterations} iterations = {stage.iterations * self.spi:,} "
                          f"steps (from {self.steps(stage, 0):,})")
        self.write("stage", stage, 0, [{"event": "start"}] * self.config.num_seeds)
        if stage.initial_eval:
            self.evaluate(stage, 0)

    def iterate(self, stage: StageSchedule, k: int) -> None:
        """Iteration ``k`` of ``stage``: train, record, show."""
        t0 = time.monotonic()
        self.state, metrics = self.trainer.iteration(self.state, stage.delay)
        rows = _per_seed(metrics)
        elapsed = time.monotonic() - t0
        self.train_seconds += elapsed
        sps = self.spi * self.config.num_seeds / elapsed
        self.write("train", stage, k + 1, [{"time": self.train_seconds, "sps": sps, **row} for row in rows])
        self.latest = rows
        self.progress.update(self.steps(stage, k + 1), self.label(stage), _mean(rows), None if self.compiling else sps)
        self.compiling = False

    def evaluate(self, stage: StageSchedule, k: int) -> None:
        """The in-training evaluation after ``k`` iterations of ``stage``, at the stage's δ."""
        tag = stage.index * 100_000 + k
        result = self.trainer.evaluate(self.state.params, stage.delay, tag, self.config.eval.num_eval_envs)
        rows = [{f"eval/{m}": float(v[i]) for m, v in result.items()} for i in range(self.config.num_seeds)]
        self.write("eval", stage, k, rows)
        mean = _mean(rows)
        steps = self.steps(stage, k)
        self.progress.log(
            f"eval @ {steps:,} steps (δ={stage.delay}): "
            + ", ".join(f"{m.split('/')[1]} {v:.3f}" for m, v in mean.items() if m.split("/")[1] in _SHOWN)
            + f" [{self.progress.position(steps)}]"
        )

    def save(self, stage: StageSchedule, k: int, stage_end: int | None) -> Path:
        meta = {
            "stage": stage.index,
            "stage_iteration": k,
            "env_steps": self.steps(stage, k),
            "iteration": self.steps(stage, k) // self.spi,
            "train_seconds": self.train_seconds,
            "config": to_json(self.config),
            "num_actions": self.trainer.env.num_actions,
            "method": self.config.method,
            "records": self.records.count,  # a resumption keeps these, so a record is never lost or doubled
        }
        path = self.folder.save(self.state, meta, self.config, stage_end, self.options.keep_checkpoints)
        self.last_save = time.monotonic()
        return path

    def end_stage(self, stage: StageSchedule) -> None:
        # The record first: a run killed between the two resumes from the previous checkpoint and
        # writes it again; the other order would lose it (the checkpoint says the stage is done).
        self.write("stage", stage, stage.iterations, [{"event": "end"}] * self.config.num_seeds)
        path = self.save(stage, stage.iterations, stage.index)
        self.progress.log(f"{self.label(stage)} done at {self.steps(stage, stage.iterations):,} steps; "
                          f"checkpoint {path.name}")

    def save_if_due(self, stage: StageSchedule, k: int) -> None:
        every = self.options.checkpoint_every_s
        if every == 0 or time.monotonic() - self.last_save >= every:
            self.save(stage, k, None)

    def close(self) -> None:
        self.progress.close()
        self.records.close()


def train_run(config: TrainConfig, options: RunOptions = RunOptions()) -> dict[str, Any]:
    """Train ``config`` into ``options.out``; returns the final evaluation (or the last metrics).

    Raises:
        ConfigError: a bad setting, a run folder that holds another run, or a refused resumption
            (different config, corrupt or missing checkpoint); nothing is written then.
    """
    run = Run(config, options)
    try:
        for stage, k0 in run.remaining():
            if k0 == 0:
                run.start_stage(stage)
            for k in range(k0, stage.iterations):
                run.iterate(stage, k)
                if (k + 1) % stage.iterations_per_period == 0:
                    run.evaluate(stage, k + 1)
                if k + 1 == stage.iterations:
                    run.end_stage(stage)
                else:
                    run.save_if_due(stage, k + 1)
        if not options.final_eval:
            return {"train": _mean(run.latest) if run.latest else {}}
        return final_evaluation(run.trainer, run.state, config, run.folder, run.records, run.progress, run.total_steps)
    finally:
        run.close()


_SHOWN = ("success_rate", "collision_rate", "timeout_rate", "mean_length", "plans_per_episode", "mean_return")


def final_evaluation(trainer: Trainer, state: TrainState, config: TrainConfig, folder: RunFolder, records: Records,
                     progress: Any, steps: int) -> dict[str, Any]:
    """Evaluation at the final δ, in the configured mode (deterministic by default), plus the
    sampled policy for comparison; writes ``final_eval.json``."""
    delay = config.final_delay
    episodes = config.eval.final_episodes
    seeds = config.seeds
    mode = config.eval.deterministic
    from rtmr.provenance import machine, today

    summary: dict[str, Any] = {
        "env": config.env.name,
        "method": config.method,
        "delay": delay,
        "episodes_per_seed": episodes,
        "deterministic": mode,
        "env_steps": steps,
        "machine": machine(),
        "date": today(),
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
