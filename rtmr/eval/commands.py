"""The ``rtmr evaluate`` and ``rtmr reproduce`` subcommands (thin wiring)."""

from __future__ import annotations

import functools
import sys
from typing import Annotated

import tyro

from rtmr.eval import reproduce as _reproduce


@functools.wraps(_reproduce.reproduce)
def reproduce(*args, **kwargs) -> None:
    # tyro reads the wrapped function's signature and docstring; bad input exits 2 (rtmr.cli), failed
    # runs 1.
    from rtmr.eval.cluster import RunsFailed

    try:
        _reproduce.reproduce(*args, **kwargs)
    except RunsFailed as err:
        print(f"rtmr reproduce: {err}", file=sys.stderr)
        raise SystemExit(1) from None


def evaluate(
    run_dir: Annotated[str, tyro.conf.Positional],
    episodes: int = 2048,
    delay: str = "20",
    batch: int = 512,
    stochastic: bool = False,
    out: str | None = None,
) -> None:
    """Evaluate a trained run on fresh episodes and write JSON (per seed, with per-episode logs).

    Args:
        run_dir: a training run folder (rtmr train --out DIR).
        episodes: evaluation episodes per seed (the paper: 2048).
        delay: δ: an integer (the paper: 20), uniform:LOW:HIGH, or categorical:D1=W1,D2=W2.
        batch: episodes run together.
        stochastic: sample actions instead of taking the most likely one (the paper: deterministic).
        out: the JSON file (default: RUN_DIR/evaluation_delay<δ>_episodes<N>.json).
    """
    from rtmr.eval.runs import evaluate_run, evaluation_path

    body = evaluate_run(run_dir, episodes=episodes, delay=delay, batch=batch, deterministic=not stochastic, out=out)
    m = body["mean"]
    print(
        f"{body['env']} {body['method']} δ={body['delay']} over {episodes} episodes × {len(body['seeds'])} seed(s): "
        f"success {m['success_rate']:.3f}, collision {m['collision_rate']:.3f}, time-out {m['timeout_rate']:.3f}, "
        f"plans/episode {m['plans_per_episode']:.2f}"
    )
    print(f"written to {out or evaluation_path(run_dir, delay, episodes, not stochastic)}")
