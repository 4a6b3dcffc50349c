"""The reproduction pipeline: train, evaluate and tabulate every method on both environments.

Layout of the output folder::

    OUT/
      <env>/<method>/seed<k>/        a training run folder (rtmr train) + its evaluation JSON
      <env>/table.md, table.csv      the paper's Table 1 (Warehouse) or 2 (Evade) layout
      <env>/runs.csv                 one row per (method, seed): the numbers the table aggregates
      <env>/metrics.png              the three metrics per method with 95% intervals
      <env>/learning_curves.png      evaluation success rate over training, band over seeds
      tables.md                      both tables, with the command, preset, seeds and machine

Every step skips what is already done, so an interrupted reproduction resumes where it stopped
(an interrupted training run resumes from its last checkpoint) and a larger ``seeds`` only adds
the new seeds.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from rtmr.core.validation import check_int
from rtmr.train.progress import duration
from rtmr.sweep.specs import TRAINED, RunSpec, Sweep, folder_name, parse_envs, parse_methods, train_spec

if TYPE_CHECKING:
    from rtmr.train.config import TrainConfig


def _steps_per_run(sweep: Sweep, spec: RunSpec) -> int:
    config = sweep.config(spec)
    return sum(s.iterations for s in config.schedule) * config.steps_per_iteration


def _measured_sps(out: Path) -> float | None:
    """Median training speed of the runs already in ``out`` (from their records)."""
    from rtmr.train.records import read_records

    speeds = []
    for run in out.glob("*/*/seed*"):
        rows = [r for r in read_records(run) if r.get("kind") == "train" and r.get("sps")]
        speeds += [r["sps"] for r in rows[2:]]  # the first iterations include compilation
    if not speeds:
        return None
    speeds.sort()
    return float(speeds[len(speeds) // 2])


def curves_of(out: Path, env: str, methods: list[str], seeds: list[int]) -> dict[str, list[tuple[list[int], list[float]]]]:
    """{method: [(steps, success) per seed]} of the in-training evaluations of ``env``'s runs."""
    from rtmr.train.records import eval_curve, read_records

    curves: dict[str, list[tuple[list[int], list[float]]]] = {}
    for method in methods:
        for seed in seeds:
            steps, values = eval_curve(read_records(RunSpec(env, method, seed).folder(out)), "success_rate", seed)
            if steps:
                curves.setdefault(method, []).append((steps, values))
    return curves


def _stage_starts(out: Path, env: str) -> list[float]:
    for config in sorted(out.glob(f"{env}/*/seed*/config.json")):
        stages = json.loads(config.read_text()).get("stages", [])
        starts, total = [], 0
        for s in stages[:-1]:
            total += s["steps"]
            starts.append(total)
        return starts
    return []


def write_outputs(out: Path, sweep: Sweep, methods: list[str], seeds: list[int], delay: str, episodes: int,
                  command: str) -> None:
    """The results table of every evaluation in ``out`` (``OUT/runs.csv``) and, per environment,
    the table, its rows and figures of the reproduction's methods and seeds (``OUT/<env>/``), from
    whatever evaluations exist."""
    from rtmr.io import atomic_write
    from rtmr.results import table as results_table
    from rtmr.results.report import family_title
    from rtmr.results.select import Selection, folder_rows
    from rtmr.results.tabulate import figure_title, footer, write_table
    from rtmr.viz.plots import plot_learning_curves

    from rtmr import registry
    from rtmr.core.delays import canonical
    from rtmr.results.table import options_text

    rows = folder_rows(out)
    results_table.write(out / results_table.FILE, rows)
    base = sweep.base
    settings = sweep.settings()
    preset_name = base.preset
    sections = []
    for name in sweep.envs:
        env_name, options = registry.identity(name, base.env.plan_cost, base.env.options)
        picked = Selection(env=env_name, options=options_text(options), preset=preset_name, methods=tuple(methods),
                           seeds=tuple(seeds), delay=canonical(delay), episodes=episodes,
                           deterministic=base.eval.deterministic).apply(rows)
        if picked.empty:
            continue
        note = f"Settings beyond the preset in every run: {settings}." if settings else ""
        env = folder_name(name)
        folder = out / env
        md = write_table(folder, picked, footer(picked, note), figure_title(picked, note))
        curves = curves_of(out, env, methods, seeds)
        if curves:
            plot_learning_curves(curves, str(folder / "learning_curves.png"),
                                 f"{family_title(picked['env'].iloc[0])}: learning curves (band: min–max over seeds)\n"
                                 f"preset {preset_name}; in-training evaluations run at the stage's δ"
                                 + (f"\n{settings}" if settings else ""),
                                 stage_boundaries=_stage_starts(out, env))
        sections.append(md)
    if sections:
        text = f"# Reproduction of Tables 1 and 2\n\nCommand: `{command}`\n\n" + "\n".join(sections)
        atomic_write(out / "tables.md", text.encode())


def reproduce(
    env: str = "both",
    preset: str = "quick",
    seeds: int | None = None,
    methods: str = "all",
    out: str = "results/quick",
    episodes: int | None = None,
    delay: str = "20",
    eval_batch: int = 512,
    first_seed: int = 0,
    progress: bool = True,
    tables_only: bool = False,
    ray: str | None = None,
    cpus_per_run: float = 1.0,
    gpus_per_run: float = 0.0,
    seeds_per_run: int = 1,
    max_retries: int = 3,
    config: TrainConfig | None = None,
) -> None:
    """Train, evaluate and tabulate every method for every seed; resumable.

    Args:
        env: environments to sweep, comma-separated: any registered name (``rtmr.names()``; a name
            without its version is the newest), or both (Warehouse and Evade, newest versions).
            Each environment's runs go to ``OUT/<family>/``, so an older version needs its own
            ``out``, as any other configuration does.
        preset: smoke (seconds per run), quick (minutes per run on a 2-core CPU), medium (at most
            15 minutes per run, Table 3's evaluation) or paper (Table 3 and the 5×10^7-step
            curriculum: hours per run on a CPU). Its values are the defaults of every setting.
        seeds: how many seeds per method (seeds first_seed .. first_seed + seeds - 1); default the
            preset's: smoke 2, quick 3, medium 5, paper 20 (the paper's).
        methods: "all" (the paper's seven) or a comma-separated list, e.g. full,freeze,fixed-clock-20.
        out: output folder; what is already in it is reused.
        episodes: evaluation episodes per seed (default the preset's: smoke 16, quick 512, medium
            and paper 2048).
        delay: δ at evaluation: an integer (the paper: 20), uniform:LOW:HIGH or categorical:D=W,...
        eval_batch: evaluation episodes run together.
        first_seed: the first seed.
        progress: show the trainer's progress bar.
        tables_only: train and evaluate nothing; write the tables and figures from the evaluations
            already in ``out`` (a partial reproduction, e.g. while another process is still training).
        ray: run each (env, method, block of seeds) as a Ray task on this cluster: ``--ray`` alone
            (the cluster on this machine, else a new local one), local, auto, HOST:PORT or
            ray://HOST:PORT. OUT must be a folder every node sees at the same path (docs/cluster.md).
        cpus_per_run: with --ray: CPUs each task declares.
        gpus_per_run: with --ray: GPUs each task declares (a fraction shares a GPU).
        seeds_per_run: with --ray: seeds trained together in one vmapped program per task.
        max_retries: with --ray: retries of a task whose worker died (it resumes from its checkpoint).
        config: every run's settings (the base of the sweep; its environment name, method and seed
            are the sweep's axes); default the preset's. On the command line every ``rtmr train``
            flag sets it (``--plan-cost 0.05 --options plan_view=ahead --learning-rate 1e-3``).
    """
    import dataclasses

    from rtmr.eval.runs import evaluate_run, evaluation_path, parse_delay
    from rtmr.sweep.cluster import ray_options
    from rtmr.sweep.specs import check_folder
    from rtmr.train.environment import build_env
    from rtmr.train.presets import SWEEPS, check_preset
    from rtmr.train.presets import preset as preset_config

    check_preset(preset)
    base = preset_config(preset) if config is None else config
    if base.preset != preset:
        base = dataclasses.replace(base, preset=preset)
    defaults = SWEEPS[preset]
    seeds = defaults.seeds if seeds is None else check_int("seeds", seeds, 1)
    parse_delay(delay)
    cluster = ray_options(ray, cpus_per_run, gpus_per_run, seeds_per_run, max_retries)
    sweep = Sweep(base, tuple(parse_envs(env)))
    method_names = parse_methods(methods)
    episodes = defaults.episodes if episodes is None else episodes
    check_int("episodes", episodes, 1)
    seed_list = list(range(first_seed, first_seed + seeds))
    root = Path(out)
    command = "rtmr reproduce " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["reproduce"] else (
        f"rtmr reproduce --env {env} --preset {preset} --seeds {seeds} --methods {methods} --out {out}")

    specs = [RunSpec(folder_name(e), m, s) for e in sweep.envs for m in method_names for s in seed_list]
    for e in sweep.envs:  # an unknown or out-of-range setting is refused here, before any training
        build_env(sweep.config(RunSpec(folder_name(e), method_names[0], first_seed)))
    for spec in specs:
        check_folder(sweep, spec, root)
    settings = sweep.settings()
    if settings:
        print(f"settings beyond the preset in every run: {settings}")
    deterministic = base.eval.deterministic
    pending = [s for s in specs if not evaluation_path(s.folder(root), delay, episodes, deterministic).exists()]
    if tables_only:
        print(f"tables only: {len(pending)} of {len(specs)} runs are not evaluated yet and are left out.")
        write_outputs(root, sweep, method_names, seed_list, delay, episodes, command)
        print(f"tables and figures written under {root}")
        return
    to_train = [s for s in pending if not (s.folder(root) / TRAINED).exists()]
    steps = {s: _steps_per_run(sweep, s) for s in to_train}
    measured = _measured_sps(root)
    sps = measured or defaults.assumed_sps
    total = sum(steps.values())
    print(
        f"reproduce: {len(specs)} runs ({len(sweep.envs)} env × {len(method_names)} methods × {seeds} seeds), "
        f"{len(specs) - len(pending)} already evaluated, {len(to_train)} to train "
        f"({total:,} environment steps), then {len(pending)} evaluations of {episodes} episodes at δ = {delay}."
    )
    if to_train:
        print(
            f"estimated training time: about {duration(total / sps)} at ~{sps:,.0f} steps/s "
            f"({'measured on earlier runs here' if measured else 'assumed for a 2-core CPU'})."
            + (" The paper preset is 5×10^7 steps per run: hours per run on a CPU." if preset == "paper" else "")
        )
    if cluster is not None:
        from rtmr.sweep.cluster import RunsFailed, run_on_ray

        trained = {s for s in pending if s not in steps}
        runs = run_on_ray(cluster, root.resolve(), pending, trained, steps, sweep, delay, episodes, eval_batch,
                          deterministic, progress)
        write_outputs(root, sweep, method_names, seed_list, delay, episodes, command)
        print(f"tables and figures written under {root}")
        failed = [r.block.label for r in runs if r.state == "failed"]
        if failed:
            raise RunsFailed(f"{len(failed)} run(s) failed: {', '.join(failed)} (their logs are listed above)")
        return
    started = time.monotonic()
    trained_steps = 0
    for i, spec in enumerate(pending, 1):
        folder = spec.folder(root)
        label = f"[{i}/{len(pending)}] {spec.env} {spec.method} seed {spec.seed}"
        if spec in steps:
            print(f"{label}: training ({steps[spec]:,} steps) in {folder}", flush=True)
            train_spec(sweep, spec, folder, progress)
            trained_steps += steps[spec]
            elapsed = time.monotonic() - started
            left = total - trained_steps
            if left > 0:
                print(f"  ETA for the remaining training: about {duration(left * elapsed / trained_steps)}", flush=True)
        mode = "deterministic" if deterministic else "sampled"
        print(f"{label}: evaluating {episodes} episodes at δ = {delay} ({mode} policy)", flush=True)
        evaluate_run(folder, episodes=episodes, delay=delay, batch=eval_batch, deterministic=deterministic,
                     progress=False)
    write_outputs(root, sweep, method_names, seed_list, delay, episodes, command)
    print(f"tables and figures written under {root}")
