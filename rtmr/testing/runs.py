"""A reproduction folder's evaluation without training: for testing tools that read such folders
(``rtmr compare``, ``rtmr table``): a config and an evaluation file."""

from __future__ import annotations

import json
from pathlib import Path


def fake_evaluation(out: str | Path, method: str, seed: int, success: float, timeout: float, plans: float = 2.0,
                    episodes: int = 16, env: str = "warehouse", delay: str = "20", machine: str = "Test CPU, 2 cores") -> Path:
    """Write ``out/<env>/<method>/seed<k>``'s deterministic evaluation at δ = ``delay`` over
    ``episodes`` episodes, as ``rtmr reproduce`` would, with the given rates (collisions are the
    rest) and plans per episode. Its per-episode outcomes: the first round(success · episodes)
    episodes succeed, the last round(timeout · episodes) time out, the others collide; every episode
    requests ``plans`` plans. The folder's config is the smoke preset's for ``env``, ``method``
    and ``seed``. Returns the run folder."""
    from rtmr.eval.runs import evaluation_path
    from rtmr import registry
    from rtmr.sweep.specs import RunSpec
    from rtmr.train.presets import preset
    from rtmr.train.run_folder import RunFolder

    folder = RunSpec(env, method, seed).folder(Path(out))
    folder.mkdir(parents=True, exist_ok=True)
    name = registry.canonical(env)
    RunFolder(folder).write_config(preset("smoke", env=name, method=method, seed=seed))
    summary = {"episodes": float(episodes), "success_rate": success, "collision_rate": 1 - success - timeout,
               "timeout_rate": timeout, "plans_per_episode": plans, "plans_delivered_per_episode": plans,
               "plans_discarded_per_episode": 0.0, "mean_length": 100.0}
    wins, outs = round(success * episodes), round(timeout * episodes)
    outcome = ["success"] * wins + ["collision"] * (episodes - wins - outs) + ["timeout"] * outs
    logs = {k: [o == k for o in outcome] for k in ("success", "collision", "timeout")}
    logs["plans_requested"] = [plans] * episodes
    body = {"env": name, "method": method, "preset": "smoke", "delay": delay, "episodes": episodes,
            "deterministic": True, "machine": machine, "date": "2026-12-20",
            "seeds": [{"seed": seed, "summary": summary, "episodes": logs}]}
    evaluation_path(folder, delay, episodes).write_text(json.dumps(body))
    return folder


def results_row(method: str = "full", seed: int = 0, success: float = 0.9, timeout: float = 0.0,
                plans: float = 2.0, **columns) -> dict:
    """One row of a results table (``rtmr.results.table``) of a Warehouse-v2 medium run evaluated
    on 16 episodes at δ = 20, with the given rates (collisions are the rest); ``columns`` override
    any column."""
    row = {"env": "Warehouse-v2", "options": "{}", "preset": "medium", "training": "{}", "method": method, "seed": seed, "delay": "20",
           "episodes": 16, "deterministic": True, "success_rate": success, "collision_rate": 1 - success - timeout,
           "timeout_rate": timeout, "plans_per_episode": plans, "plans_delivered_per_episode": plans,
           "plans_discarded_per_episode": 0.0, "mean_length": 100.0, "machine": "Test CPU, 2 cores",
           "date": "2026-12-20"}
    row.update(columns)
    return row


def write_results(path: str | Path, rows: list[dict]) -> Path:
    """``rows`` (``results_row``) written as a results table file."""
    from rtmr.results import table

    table.write(Path(path), table.frame(rows))
    return Path(path)
