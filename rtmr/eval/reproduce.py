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
from typing import Any

from rtmr.core.validation import ConfigError, check_int
from rtmr.eval.runs import ENVS, TRAINED, RunSpec, Variant, env_family, train_spec

DEFAULT_EPISODES = {"smoke": 16, "quick": 512, "medium": 2048, "paper": 2048}
#: Seeds per method when ``--seeds`` is not given (the paper: 20).
DEFAULT_SEEDS = {"smoke": 2, "quick": 3, "medium": 5, "paper": 20}
#: Assumed training speed for the up-front estimate before any run has been measured
#: (steps per second, one seed, 2-core CPU; see the README's benchmark section).
ASSUMED_SPS = {"smoke": 2000.0, "quick": 3000.0, "medium": 6000.0, "paper": 3000.0}


def parse_envs(text: str) -> list[str]:
    """The folder names (``warehouse``, ``evade``) of a comma-separated ``--env``; a version
    (``Warehouse-v0``) counts as its environment here, and ``env_versions`` keeps which one."""
    if text in ("both", "all"):
        return list(ENVS)
    names = [env_family(t)[0] for t in text.split(",")]
    if len(set(names)) < len(names):
        raise ConfigError(f"env={text!r} is not allowed: it names an environment twice")
    return names


def parse_methods(text: str) -> list[str]:
    from rtmr.train.methods import paper_methods, parse_method

    if text == "all":
        return list(paper_methods())
    return [str(parse_method(t)) for t in text.split(",")]


def _steps_per_run(preset_name: str, env: str, method: str) -> int:
    from rtmr.train.presets import preset

    config = preset(preset_name, env=ENVS[env], method=method)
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


def _hours(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def deterministic_eval(preset_name: str) -> bool:
    """Whether the preset evaluates the most likely action (paper) or samples (quick)."""
    from rtmr.train.presets import preset

    return preset(preset_name).eval.deterministic


def collect(out: Path, envs: list[str], methods: list[str], seeds: list[int], delay: str, episodes: int,
            deterministic: bool = True):
    """{env: {method: [per-seed summaries]}} and {env: {method: [(steps, success) per seed]}}."""
    from rtmr.eval.runs import evaluated_seeds
    from rtmr.train.records import read_records

    results: dict[str, dict[str, list[dict[str, float]]]] = {}
    curves: dict[str, dict[str, list[tuple[list[int], list[float]]]]] = {}
    for env in envs:
        results[env], curves[env] = {}, {}
        for method in methods:
            for seed in seeds:
                folder = RunSpec(env, method, seed).folder(out)
                summaries = evaluated_seeds(folder, delay, episodes, deterministic)
                if not summaries:
                    continue  # not evaluated yet (still training): in neither the table nor the curves
                results[env].setdefault(method, []).extend({**s, "seed": k} for k, s in summaries.items())
                # A stage's closing and the next stage's opening evaluation share a step: keep the later.
                by_step = {r["step"]: r["eval/success_rate"] for r in read_records(folder)
                           if r.get("kind") == "eval" and "eval/success_rate" in r}
                if by_step:
                    steps = sorted(by_step)
                    curves[env].setdefault(method, []).append((steps, [by_step[s] for s in steps]))
    return results, curves


def _stage_starts(out: Path, env: str) -> list[float]:
    for config in sorted(out.glob(f"{env}/*/seed*/config.json")):
        stages = json.loads(config.read_text()).get("stages", [])
        starts, total = [], 0
        for s in stages[:-1]:
            total += s["steps"]
            starts.append(total)
        return starts
    return []


def write_tables(folder: Path, env: str, results: dict[str, list[dict[str, float]]], delay: str,
                 deterministic: bool, footer: str, figure_title: str) -> str:
    """One environment's table (``table.md``, ``table.csv``), per-run table (``runs.csv``) and bar
    chart (``metrics.png``) in ``folder``, from {method: [per-seed summaries with "seed"]}.

    Returns:
        The Markdown table.
    """
    from rtmr.eval.tables import csv_table, markdown_table, metric_panels, runs_csv
    from rtmr.io import atomic_write
    from rtmr.viz.plots import plot_metrics

    md = markdown_table(env, results, footer)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "table.md", md.encode())
    atomic_write(folder / "table.csv", csv_table(env, results).encode())
    atomic_write(folder / "runs.csv", runs_csv(env, results, delay, deterministic).encode())
    plot_metrics(*metric_panels(env, results), str(folder / "metrics.png"), figure_title)
    return md


def write_outputs(out: Path, envs: list[str], methods: list[str], seeds: list[int], delay: str, episodes: int,
                  preset_name: str, command: str, variant: Variant = Variant()) -> dict[str, Any]:
    """Tables (Markdown, CSV) and figures from whatever evaluations exist; a variant's settings
    are named in every table's footer and figure's title."""
    from rtmr.eval.runs import machine
    from rtmr.eval.tables import ENV_TITLES, PAPER_COLUMNS_NOTE
    from rtmr.io import atomic_write
    from rtmr.viz.plots import plot_learning_curves

    deterministic = deterministic_eval(preset_name)
    results, curves = collect(out, envs, methods, seeds, delay, episodes, deterministic)
    settings = variant.describe() if variant != Variant() else ""
    setting = f"\n{settings}" if settings else ""  # a third title line
    host = machine()
    sections = []
    for env in envs:
        if not results[env]:
            continue
        n = sorted({len(v) for v in results[env].values()})
        footer = (f"Variant: {settings} in every run. " if settings else "") + (
            f"Preset `{preset_name}`, seeds {seeds[0]}–{seeds[-1]} ({'/'.join(map(str, n))} per method), "
            f"{episodes} evaluation episodes per seed at δ = {delay}, "
            f"{'deterministic' if deterministic else 'sampled (stochastic)'} policy; "
            f"mean ± 95% Student-t half-width over seeds. Machine: {host}. {PAPER_COLUMNS_NOTE}"
        )
        folder = out / env
        title = ENV_TITLES.get(env, env)
        mode = "deterministic" if deterministic else "sampled"
        md = write_tables(folder, env, results[env], delay, deterministic, footer,
                          f"{title}: mean ± 95% CI over seeds\npreset {preset_name}, {episodes} episodes/seed, "
                          f"δ = {delay}, {mode} policy{setting}")
        if curves[env]:
            plot_learning_curves(curves[env], str(folder / "learning_curves.png"),
                                 f"{title}: learning curves (band: min–max over seeds)\npreset {preset_name}; "
                                 f"in-training evaluations run at the stage's δ{setting}",
                                 stage_boundaries=_stage_starts(out, env))
        sections.append(md)
    if sections:
        text = f"# Reproduction of Tables 1 and 2\n\nCommand: `{command}`\n\n" + "\n".join(sections)
        atomic_write(out / "tables.md", text.encode())
    return results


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
    plan_cost: float | None = None,
    options: tuple[str, ...] = (),
) -> None:
    """Train, evaluate and tabulate every method for every seed; resumable.

    Args:
        env: warehouse, evade, or both (each its newest version); or a version, e.g. Warehouse-v0
            (its runs go to the same ``OUT/warehouse`` folders, so an older version needs its own
            ``out``, as any variant does).
        preset: smoke (seconds per run), quick (minutes per run on a 2-core CPU), medium (at most
            15 minutes per run, Table 3's evaluation) or paper (Table 3 and the 5×10^7-step
            curriculum: hours per run on a CPU).
        seeds: how many seeds per method (seeds first_seed .. first_seed + seeds - 1); default the
            preset's: smoke 2, quick 3, medium 5, paper 20 (the paper's).
        methods: "all" (the paper's seven) or a comma-separated list, e.g. full,freeze,fixed-clock-20.
        out: output folder; what is already in it is reused.
        episodes: evaluation episodes per seed (default: smoke 16, quick 512, medium and paper 2048).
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
        plan_cost: r^p for every run (default: the preset's, 0.01 as the paper's).
        options: further environment settings for every run as NAME=VALUE, e.g. plan_view=ahead
            collision_refund=1.0 (``rtmr.make``'s; docs/environments.md). A variant needs its own
            ``out``: a folder holding runs of another configuration is refused.
    """
    from rtmr.eval.cluster import ray_options
    from rtmr.eval.runs import check_folder, evaluate_run, evaluation_path, parse_delay, spec_config
    from rtmr.train.environment import build_env
    from rtmr.train.presets import check_preset

    check_preset(preset)
    variant = Variant.parse(plan_cost, options, env)
    seeds = DEFAULT_SEEDS[preset] if seeds is None else check_int("seeds", seeds, 1)
    parse_delay(delay)
    cluster = ray_options(ray, cpus_per_run, gpus_per_run, seeds_per_run, max_retries)
    env_names = parse_envs(env)
    method_names = parse_methods(methods)
    episodes = DEFAULT_EPISODES[preset] if episodes is None else episodes
    check_int("episodes", episodes, 1)
    seed_list = list(range(first_seed, first_seed + seeds))
    root = Path(out)
    command = "rtmr reproduce " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["reproduce"] else (
        f"rtmr reproduce --env {env} --preset {preset} --seeds {seeds} --methods {methods} --out {out}")

    specs = [RunSpec(e, m, s) for e in env_names for m in method_names for s in seed_list]
    for e in env_names:  # an unknown or out-of-range setting is refused here, before any training
        build_env(spec_config(RunSpec(e, method_names[0], first_seed), preset, variant))
    for spec in specs:
        check_folder(spec, root, preset, variant)
    if variant != Variant():
        print(f"variant: {variant.describe()} in every run")
    deterministic = deterministic_eval(preset)
    pending = [s for s in specs if not evaluation_path(s.folder(root), delay, episodes, deterministic).exists()]
    if tables_only:
        print(f"tables only: {len(pending)} of {len(specs)} runs are not evaluated yet and are left out.")
        write_outputs(root, env_names, method_names, seed_list, delay, episodes, preset, command, variant)
        print(f"tables and figures written under {root}")
        return
    to_train = [s for s in pending if not (s.folder(root) / TRAINED).exists()]
    steps = {s: _steps_per_run(preset, s.env, s.method) for s in to_train}
    measured = _measured_sps(root)
    sps = measured or ASSUMED_SPS[preset]
    total = sum(steps.values())
    print(
        f"reproduce: {len(specs)} runs ({len(env_names)} env × {len(method_names)} methods × {seeds} seeds), "
        f"{len(specs) - len(pending)} already evaluated, {len(to_train)} to train "
        f"({total:,} environment steps), then {len(pending)} evaluations of {episodes} episodes at δ = {delay}."
    )
    if to_train:
        print(
            f"estimated training time: about {_hours(total / sps)} at ~{sps:,.0f} steps/s "
            f"({'measured on earlier runs here' if measured else 'assumed for a 2-core CPU'})."
            + (" The paper preset is 5×10^7 steps per run: hours per run on a CPU." if preset == "paper" else "")
        )
    if cluster is not None:
        from rtmr.eval.cluster import RunsFailed, run_on_ray

        trained = {s for s in pending if s not in steps}
        runs = run_on_ray(cluster, root.resolve(), pending, trained, steps, preset, delay, episodes, eval_batch,
                          deterministic, progress, variant)
        write_outputs(root, env_names, method_names, seed_list, delay, episodes, preset, command, variant)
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
            train_spec(spec, folder, preset, progress, variant=variant)
            trained_steps += steps[spec]
            elapsed = time.monotonic() - started
            left = total - trained_steps
            if left > 0:
                print(f"  ETA for the remaining training: about {_hours(left * elapsed / trained_steps)}", flush=True)
        mode = "deterministic" if deterministic else "sampled"
        print(f"{label}: evaluating {episodes} episodes at δ = {delay} ({mode} policy)", flush=True)
        evaluate_run(folder, episodes=episodes, delay=delay, batch=eval_batch, deterministic=deterministic,
                     progress=False)
    write_outputs(root, env_names, method_names, seed_list, delay, episodes, preset, command, variant)
    print(f"tables and figures written under {root}")
