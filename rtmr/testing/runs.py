"""A reproduction folder's evaluation without training: for testing tools that read such folders
(``rtmr compare``, ``rtmr table``)."""

from __future__ import annotations

import json
from pathlib import Path


def fake_evaluation(out: str | Path, method: str, seed: int, success: float, timeout: float, plans: float = 2.0,
                    episodes: int = 16, env: str = "warehouse", delay: str = "20") -> Path:
    """Write ``out/<env>/<method>/seed<k>``'s deterministic evaluation at δ = ``delay`` over
    ``episodes`` episodes, as ``rtmr reproduce`` would, with the given rates (collisions are the
    rest) and plans per episode. Its per-episode outcomes: the first round(success · episodes)
    episodes succeed, the last round(timeout · episodes) time out, the others collide; every episode
    requests ``plans`` plans. Returns the run folder."""
    from rtmr.eval.runs import RunSpec, evaluation_path

    folder = RunSpec(env, method, seed).folder(Path(out))
    folder.mkdir(parents=True, exist_ok=True)
    summary = {"episodes": float(episodes), "success_rate": success, "collision_rate": 1 - success - timeout,
               "timeout_rate": timeout, "plans_per_episode": plans}
    wins, outs = round(success * episodes), round(timeout * episodes)
    outcome = ["success"] * wins + ["collision"] * (episodes - wins - outs) + ["timeout"] * outs
    logs = {k: [o == k for o in outcome] for k in ("success", "collision", "timeout")}
    logs["plans_requested"] = [plans] * episodes
    body = {"seeds": [{"seed": seed, "summary": summary, "episodes": logs}]}
    evaluation_path(folder, delay, episodes).write_text(json.dumps(body))
    return folder
