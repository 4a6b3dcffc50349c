"""``rtmr render``: draw an episode of a policy in a gridworld to a GIF or a PNG; ``rtmr curves``:
learning curves of run folders, and where their plan bits collapsed."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import tyro

from rtmr.core.validation import ConfigError, check_int, check_number


def checkpoint_policy(path: str, env: Any) -> Any:
    """The trained policy of a run folder or checkpoint, with its method applied on the real-time
    ``env``, as
    ``(key, state, observation) -> action`` for one unbatched environment (deterministic)."""
    import jax

    from rtmr.train.policy import load_policy, make_act

    act = make_act(load_policy(path), env, deterministic=True)

    def one(key, state, observation):
        batched = jax.tree.map(lambda x: x[None], (key, state, observation))
        return act(*batched)[0]

    return one


def render(
    env: str = "warehouse",
    policy: str = "heuristic",
    out: str = "episode.gif",
    seed: int = 0,
    delay: int = 2,
    steps: int = 500,
    checkpoint: str | None = None,
    options: tuple[str, ...] = (),
) -> None:
    """Render one episode of a policy: a GIF of every step, or with a ``.png`` out its last frame.

    Args:
        env: environment name (warehouse, evade, glide, ...).
        policy: random, heuristic, stay or standin (``rtmr.agents.scripted``; ignored when a checkpoint
            is given); on Glide, standin is the one that drives the point mass to its goal.
        out: output file, ``.gif`` for the episode, ``.png`` for one frame (the last one drawn).
        seed: random seed of the episode.
        delay: planning delay δ in steps.
        steps: most steps to run; the episode may end sooner.
        checkpoint: a run folder or checkpoint file whose trained policy (with its method) to render
            instead of a scripted one; the environment is then the run's own.
        options: further environment settings as NAME=VALUE for a scripted policy, e.g.
            robot_routes=floor (``rtmr.make``'s; a checkpoint's run brings its own).
    """
    import jax

    import rtmr
    from rtmr.core.vector import record_episode
    from rtmr.viz import viewer

    check_int("steps", steps, 0)
    if not out.lower().endswith((".gif", ".png")):
        raise ConfigError(f"out={out!r} is not allowed: out must end in .gif or .png")
    if checkpoint is not None and options:
        raise ConfigError(f"options={list(options)} is not allowed with checkpoint: the run's environment is its own")
    if checkpoint is not None:
        from rtmr.train.policy import make_env

        rt_env, params = make_env(checkpoint, delay=delay)  # the environment the run trained on
        fn = checkpoint_policy(checkpoint, rt_env)
    else:
        from rtmr.agents.scripted import scripted_policy
        from rtmr.train.config import parse_options

        rt_env, params = rtmr.make(env, delay=delay, **parse_options(list(options)))
        fn = scripted_policy(policy, rt_env, params)
    name = "checkpoint" if checkpoint is not None else policy
    title = f"{rt_env.env.name} / {name}"
    history = record_episode(rt_env, params, fn, jax.random.key(seed), steps)
    if out.lower().endswith(".png"):
        state, observation = history[-1]
        viewer.save_png(viewer.render_frame(rt_env, state, params, observation, title=title), out)
    else:
        frames = [viewer.render_frame(rt_env, s, params, o, title=title) for s, o in history]
        viewer.save_gif(frames, out)
    metrics = {k: float(v) for k, v in history[-1][0].env_state.__dict__.items() if k in ("success", "collision", "timeout")}
    print(f"wrote {out}: {len(history) - 1} steps, {metrics}")


def curves(
    runs: Annotated[tuple[str, ...], tyro.conf.Positional, tyro.conf.arg(metavar="RUN")],
    out: str = "curves.png",
    labels: tuple[str, ...] = (),
    metric: str = "success_rate",
    title: str | None = None,
    start: int = 0,
    collapse: float = 0.05,
) -> None:
    """Learning curves of run folders, from their in-training evaluations (also of runs still training),
    and where each seed's plan bit collapsed (its evaluations asking for almost no plans).

    Args:
        runs: run folders (``rtmr train --out``, or ``OUT/<env>/<method>/seed<k>`` of a reproduction;
            ``OUT/<env>/<method>`` draws all its seeds, with a band over them).
        out: the PNG to write.
        labels: one legend label per run (default: each folder's name).
        metric: an evaluation metric: success_rate, collision_rate, timeout_rate, plans_per_episode, ...
        title: the figure's title.
        start: leave out the evaluations before this step (``--start 1``: all but the untrained
            policy's, whose tens to hundreds of plans an episode flatten a plans curve).
        collapse: an evaluation asking for fewer plans an episode than this counts as the plan bit
            collapsed; each seed's collapses are printed (0: none are).
    """
    from rtmr.viz.plots import plot_runs

    check_number("collapse", collapse, 0)
    print(plot_runs(runs, out, labels or None, metric, title, start))
    if collapse > 0:
        for line in collapse_report(runs, labels or [Path(r).name for r in runs], collapse):
            print(line)


def collapse_report(runs: Sequence[str], labels: Sequence[str], below: float) -> list[str]:
    """A heading, then one line per run and seed: where its plan bit collapsed (fewer than ``below``
    plans an episode in consecutive in-training evaluations) and when it asked again, or ``none``."""
    from rtmr.train.records import plan_bit_collapses, read_seed_records

    lines = [f"In-training evaluations asking for under {below:g} plans an episode (a collapsed plan bit):"]
    for run, label in zip(runs, labels):
        records = read_seed_records(Path(run))
        for seed in sorted({r["seed"] for r in records if r.get("kind") == "eval"}):
            spans = plan_bit_collapses(records, seed, below)
            text = "; ".join(
                f"{first / 1e6:.1f}" + (f"-{last / 1e6:.1f}" if last != first else "") + f" M steps (δ = {delay}), "
                + (f"asking again from {again / 1e6:.1f} M" if again is not None else "not asking again")
                for first, last, delay, again in spans)
            lines.append(f"  {label} seed {seed}: {text or 'none'}")
    return lines
