"""A reproduction folder's evaluation without training: for testing tools that read such folders
(``rtmr compare``, ``rtmr table``)."""

from __future__ import annotations

import json
from pathlib import Path


def fake_evaluation(out: str | Path, method: str, seed: int, success: float, timeout: float, plans: float = 2.0,
                    episodes: int = 16, env: str = "warehouse", delay: str = "20") -> Path:
    """Write ``out/<env>/<method>/seed<k>``'s deterministic evaluation at δ = ``delay`` over
    ``episodes`` episodes, as ``rtmr reproduce`` would, with the given rates (collisions are the
    rest) and plans per episode. Returns the run folder."""
    from rtmr.eval.runs import RunSpec, evaluation_path

    folder = RunSpec(env, method, seed).folder(Path(out))
    folder.mkdir(parents=True, exist_ok=True)
    summary = {"episodes": float(episodes), "success_rate": success, "collision_rate": 1 - success - timeout,
               "timeout_rate": timeout, "plans_per_episode": plans}
    evaluation_path(folder, delay, episodes).write_text(json.dumps({"seeds": [{"seed": seed, "summary": summary}]}))
    return folder
