"""``rtmr evaluate`` and the rows ``rtmr train`` leaves: an evaluation of a run folder, recorded in
the folder's results table (``RUN/runs.csv``, ``rtmr.results.table.write_folder``). They live here,
above both training and evaluation, since the results table is built from both."""

from __future__ import annotations

from typing import Annotated

import tyro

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
        out: the JSON file (default: RUN_DIR/evaluation_delay<δ>_episodes<N>.json, whose rows then
            join RUN_DIR/runs.csv).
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
    if out is None:  # the run's own evaluation file: its rows join the run's results table
        from rtmr.results.select import write_folder
        from rtmr.results.table import FILE

        write_folder(run_dir)
        print(f"rows in {run_dir}/{FILE}")


def train(argv: list[str]) -> None:
    """``rtmr train ARGS``: train (``rtmr.train.commands``), then record the final evaluation's rows
    in the run folder's results table."""
    from rtmr.results.select import write_folder
    from rtmr.train.commands import parse
    from rtmr.train.loop import train_run

    config, run = parse(argv).resolved()
    result = train_run(config, run)
    if run.final_eval and "seeds" in result:
        write_folder(run.out)


def train_command() -> None:
    """Train a policy with PPO and the delay curriculum; writes a run folder (rtmr train --help)."""
    # The entry ``rtmr --help`` lists (tyro shows this docstring whole, so the note is here):
    # ``rtmr.cli`` hands ``rtmr train ARGS`` to ``train`` before tyro sees them, because the
    # defaults depend on ``--preset``; called directly, this trains the ``quick`` preset's defaults.
    train([])
