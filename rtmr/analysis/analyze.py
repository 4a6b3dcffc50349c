"""``rtmr analyze``: when, why and how often trained agents plan (records, figures, a summary).

For each run folder: its newest checkpoint, its method applied, run through the evaluation rollout
(``rtmr.analysis.records``) at δ (default: the run's final-evaluation δ) in the run's evaluation
mode (default: ``eval.deterministic`` of its config; the quick preset samples). Writes into
``--out`` (default ``RUN_DIR/analysis`` for one run, ``./analysis`` for several):

* ``steps-<label>.csv.gz``, ``episodes-<label>.csv.gz``: the per-step and per-episode records;
* ``summary.md``, ``summary.json``: one row per run;
* ``request_probability.png``, ``request_timing.png``, ``timeouts.png`` (the runs overlaid or side
  by side) and ``timeline-<label>.png`` per run.

``docs/analysis.md`` explains the fields and shows an analysis of the quick-preset runs.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import tyro

from rtmr.core.validation import ConfigError


def analyze(
    run_dirs: Annotated[tuple[str, ...], tyro.conf.Positional],
    episodes: int = 256,
    delay: str | None = None,
    deterministic: bool = False,
    sampled: bool = False,
    out: str | None = None,
    batch: int = 256,
    seed_index: int = 0,
    timelines: int = 3,
) -> None:
    """Record trained-policy rollouts step by step and draw when, why and how often they plan.

    Args:
        run_dirs: one or more training run folders (rtmr train --out DIR).
        episodes: evaluation episodes per run (the same start states as rtmr evaluate).
        delay: δ: an integer, uniform:LOW:HIGH or categorical:D1=W1,... (default: each run's
            final-evaluation δ).
        deterministic: take the most likely action (default: each run's eval.deterministic).
        sampled: sample actions (default: each run's eval.deterministic).
        out: output folder (default RUN_DIR/analysis for one run, ./analysis for several).
        batch: episodes run together.
        seed_index: which seed of a multi-seed run.
        timelines: episodes drawn in each run's timeline figure.
    """
    try:
        if deterministic and sampled:
            raise ConfigError("--deterministic and --sampled are not allowed together: give one or neither")
        mode = True if deterministic else False if sampled else None
        result = analyze_runs(run_dirs, episodes=episodes, delay=delay, deterministic=mode, out=out, batch=batch,
                              seed_index=seed_index, timelines=timelines)
    except ConfigError as err:
        print(f"rtmr analyze: error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(result["markdown"], end="")
    print(f"written to {result['out']}")


def run_names(run_dirs: Sequence[str]) -> list[str]:
    """Names that tell the analysed runs apart: the parts of their paths that differ (``full`` and
    ``fixed-clock-20`` for two methods of one reproduction, ``medium`` and ``medium-ahead`` for one
    method of two), or the folder's name where that is all there is; a run given twice gets -2."""
    parts = [Path(r).resolve().parts for r in run_dirs]
    longest = max(len(p) for p in parts)
    padded = [("",) * (longest - len(p)) + p for p in parts]
    differ = [i for i in range(longest) if len({p[i] for p in padded}) > 1]
    names = ["_".join(p[i] for i in differ if p[i]) or p[-1] for p in padded]
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return out


def label_of(meta: dict[str, Any]) -> str:
    """A file-name-safe label: ``<name>-d<δ>-<mode>`` (``run_names``; the folder's name for one run)."""
    delay = "".join(c if c.isalnum() or c in ".-" else "-" for c in str(meta["delay"])).strip("-")
    name = "".join(c if c.isalnum() or c in ".-_" else "-" for c in meta.get("name", Path(meta["run"]).name))
    return f"{name}-d{delay}-{'det' if meta['deterministic'] else 'sampled'}"


def analyze_runs(
    run_dirs: tuple[str, ...] | list[str],
    episodes: int = 256,
    delay: str | int | None = None,
    deterministic: bool | None = None,
    out: str | Path | None = None,
    batch: int = 256,
    seed_index: int = 0,
    timelines: int = 3,
) -> dict[str, Any]:
    """The whole analysis; returns {"out", "summaries", "markdown", "records", "files"}."""
    from rtmr.analysis import records as behaviour
    from rtmr.eval.runs import parse_delay
    from rtmr.provenance import machine
    from rtmr.train.policy import load_config, load_policy, make_env
    from rtmr.analysis import figures

    if not run_dirs:
        raise ConfigError("run_dirs is empty: give at least one run folder")
    out = Path(out) if out is not None else (Path(run_dirs[0]) / "analysis" if len(run_dirs) == 1 else Path("analysis"))
    all_records, files = [], []
    walls = []
    names = run_names(run_dirs)
    methods = []
    for run in run_dirs:
        if not Path(run).is_dir():
            raise ConfigError(f"run_dir={run!r} is not allowed: no such folder")
        methods.append(load_config(run).method)
    for run, name in zip(run_dirs, names):
        loaded = load_policy(run, seed_index=seed_index)
        config = loaded.config
        env, params = make_env(config)
        distribution = parse_delay(delay if delay is not None else config.final_delay)
        params = params.replace(delay=distribution)
        mode = config.eval.deterministic if deterministic is None else deterministic
        described = distribution.describe()  # "fixed(20)" is written "20"
        meta = {"run": str(run), "env": config.env.name, "options": dict(config.env.options),
                "method": config.method, "preset": config.preset,
                "delay": described[6:-1] if described.startswith("fixed(") else described,
                "deterministic": bool(mode), "seed": config.seed + seed_index, "machine": machine(), "name": name,
                # what the figures add to the method where several runs share it
                "tag": name if methods.count(config.method) > 1 else ""}
        meta["label"] = label_of(meta)
        print(f"analysing {run}: {config.env.name} {config.method}, δ={meta['delay']}, "
              f"{'deterministic' if mode else 'sampled'}, {episodes} episodes", flush=True)
        records = behaviour.collect(env, params, loaded, episodes, bool(mode), batch=batch, meta=meta)
        agree = behaviour.check_counters(records)
        if not all(agree.values()):
            raise RuntimeError(f"{run}: the step records disagree with the wrapper's counters: {agree}")
        for kind, table in (("steps", records.steps), ("episodes", records.episodes)):
            path = out / f"{kind}-{meta['label']}.csv.gz"
            behaviour.write_table(path, table)
            files.append(path)
        all_records.append(records)
        walls.append(behaviour.wall_grid(env.env))

    summaries = [behaviour.summarise_behaviour(r) for r in all_records]
    markdown = behaviour.markdown_table(summaries)
    (out / "summary.md").write_text(markdown)
    (out / "summary.json").write_text(json.dumps(_nan_to_none(summaries), indent=1, allow_nan=False) + "\n")
    files += [out / "summary.md", out / "summary.json"]

    figures.plot_request_probability(all_records, str(out / "request_probability.png"))
    figures.plot_request_timing(all_records, str(out / "request_timing.png"))
    figures.plot_timeout_map(all_records, walls, str(out / "timeouts.png"))
    files += [out / "request_probability.png", out / "request_timing.png", out / "timeouts.png"]
    for r in all_records:
        path = out / f"timeline-{r.meta['label']}.png"
        figures.plot_timelines(r, str(path), n=timelines)
        files.append(path)
    return {"out": out, "summaries": summaries, "markdown": markdown, "records": all_records, "files": files}


def _nan_to_none(value: Any) -> Any:
    """NaN (nothing to average, e.g. no requests) as JSON null, so the file is strict JSON."""
    if isinstance(value, float) and value != value:
        return None
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    return value
