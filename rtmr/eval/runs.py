"""Evaluating trained run folders: one JSON per (run, δ, episodes), with per-episode logs.

A run folder (``rtmr train --out DIR``) holds the config and checkpoints; ``evaluate_run`` loads
its newest checkpoint, applies the run's method (freeze, avoid, fixed-N: the fixed part of the
action is part of the policy being evaluated) and runs the evaluation protocol of
``rtmr.eval.evaluate`` for each of the run's seeds.
"""

from __future__ import annotations

import platform
import os
from pathlib import Path
from typing import Any

from rtmr.core import delays as delays_lib
from rtmr.core.validation import ConfigError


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
        report = None
        if progress:
            def report(done, total, index=index):
                print(f"  evaluating {run_dir} seed {config.seed + index}: {done}/{total} episodes", flush=True)
        result = evaluate(env, params, act, episodes=episodes, batch=batch, progress=report)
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
