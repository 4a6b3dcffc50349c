"""``rtmr screen``: what a world asks of meta-reasoning, measured with scripted stand-ins in
seconds, before any training (``rtmr.agents.standins``).

Every stand-in runs the same evaluation episodes (the protocol's keys, ``rtmr.eval.evaluate``) at
one δ. Per stand-in: success, collision (split by whether a plan was being computed when it
happened: for Freeze that is a collision while standing), time-out, plans per episode, and the
share of steps with the goal in view. Two rows
measure the world rather than a method: ``one plan`` (never asks again after the first plan) and
``no obstacles`` (the base rule with every obstacle removed: the fewest plans an episode needs);
``safe freeze`` is the danger of waiting that no timing avoids (it asks only when no obstacle is
within the threat distance, δ × the obstacles' speed + contact).
"""

from __future__ import annotations

import json as json_lib
from typing import Annotated, Any, Literal

import numpy as np
import tyro

from rtmr.core.validation import ConfigError, check_int

#: The rows of the screen, in order.
STANDINS = ("freeze", "avoid", "fixed-clock-10", "fixed-clock-20", "fixed-clock-40", "fixed-clock-80", "timing",
            "one-plan", "safe-freeze", "no-obstacles")
LABELS = {"freeze": "Freeze (stand-in)", "avoid": "Avoid (stand-in)", "timing": "learned timing (stand-in)",
          "one-plan": "one plan only", "safe-freeze": "Freeze, asks only when safe", "no-obstacles": "no obstacles"}


def standin(name: str, env: Any, delay: int, sight: str = "state"):
    """The stand-in policy ``name`` of ``STANDINS`` for the real-time ``env`` (its world's
    ``standins.body_for``, the dodge reading ``sight``): policy(key, state, observation, params)."""
    from rtmr.agents import standins

    base = standins.base_rule(env, sight)
    if name in ("timing", "no-obstacles"):
        return base
    if name == "one-plan":
        return standins.one_plan(base, env.n_control)
    if name == "safe-freeze":
        return standins.safe_freeze(base, env, standins.body_for(env), delay)
    return standins.with_method(base, name, env)


def run_standins(names: list[str], env_name: str, options: dict[str, Any], delay: int, episodes: int,
                 batch: int = 256, sight: str = "state") -> dict[str, dict[str, float]]:
    """Each stand-in's metrics over the same ``episodes`` evaluation episodes (fractions and
    per-episode means), on one world, the dodge reading ``sight`` (``standins.SIGHTS``). The
    stand-ins of one world share one compiled rollout (the stand-in is a traced index), so a screen
    compiles once per world."""
    return run_worlds([(options, names)], env_name, delay, episodes, batch, sight=sight)[0]


def static_key(env_name: str, options: dict[str, Any]) -> str:
    """The part of ``options`` that needs its own compiled rollout (the environment's constructor
    and the wrapper's static settings), as text; worlds that differ only in traced settings
    (``obstacle_clearance``, ``start_distance``, ...) share one compile."""
    import rtmr

    where = rtmr.registry.settings(env_name)
    static = set(where["static"]) | set(rtmr.registry.WRAPPER_STATIC)
    return json_lib.dumps({k: v for k, v in sorted(options.items()) if k in static}, sort_keys=True, default=str)


def run_worlds(worlds: list[tuple[dict[str, Any], list[str]]], env_name: str, delay: int, episodes: int,
               batch: int = 256, progress: Any = None, sight: str = "state") -> list[dict[str, dict[str, float]]]:
    """``run_standins`` for many worlds: ``worlds`` is [(options, stand-in names)], the result one
    {stand-in: metrics} per world, in order. ``no-obstacles`` runs on the world with every obstacle
    removed (``num_obstacles=0``). Worlds with the same static settings (``static_key``) share one
    compiled rollout, their traced settings passed as arguments, so a grid over clearances or
    distances compiles once per view and floor. ``progress(done, total)`` is called after each
    world's rollouts of one compile group; ``sight`` is what the stand-ins' dodge reads."""
    jobs, owners = [], []
    for i, (options, names) in enumerate(worlds):
        present = [n for n in names if n != "no-obstacles"]
        if present:
            jobs.append((options, present))
            owners.append(i)
        if "no-obstacles" in names:
            jobs.append(({**options, "num_obstacles": 0}, ["no-obstacles"]))
            owners.append(i)
    out: list[dict[str, dict[str, float]]] = [{} for _ in worlds]
    for owner, got in zip(owners, _run_jobs(jobs, env_name, delay, episodes, batch, progress, sight)):
        out[owner] |= got
    return [{n: r[n] for n in names} for r, (_, names) in zip(out, worlds)]


def _run_jobs(worlds: list[tuple[dict[str, Any], list[str]]], env_name: str, delay: int, episodes: int,
              batch: int, progress: Any, sight: str) -> list[dict[str, dict[str, float]]]:
    """``run_worlds`` once each world's stand-ins run on that world as it is."""
    import jax
    import jax.numpy as jnp

    import rtmr
    from rtmr.agents.standins import goal_in_view
    from rtmr.core.vector import episode_keys, in_chunks, run_episodes
    from rtmr.eval.evaluate import EVAL_SEED, horizon

    built = [rtmr.make(env_name, delay=delay, **options) for options, _ in worlds]  # refuses bad settings first
    groups: dict[tuple[str, int], list[int]] = {}
    for i, ((options, _), (_, params)) in enumerate(zip(worlds, built)):
        groups.setdefault((static_key(env_name, options), horizon(params)), []).append(i)
    size = min(batch, episodes)
    out: list[dict[str, dict[str, float]]] = [{} for _ in worlds]
    done = 0
    for (_, steps), members in groups.items():
        env = built[members[0]][0]
        names = list(dict.fromkeys(n for i in members for n in worlds[i][1]))
        policies = [standin(n, env, delay, sight) for n in names]

        def one(index, key, state, observation, params, policies=policies):
            return jax.lax.switch(index, policies, key, state, observation, params)

        def trace(keys, states, observations, actions, transition):
            return {"goal_in_view": jax.vmap(goal_in_view)(observations)}

        @jax.jit
        def rollout(index, ids, params, env=env, one=one, steps=steps):
            act = lambda k, s, o: jax.vmap(one, in_axes=(None, 0, 0, 0, None))(index, k, s, o, params.env)  # noqa: E731
            return run_episodes(env, act, params, episode_keys(jax.random.key(EVAL_SEED), ids), steps, trace)

        for i in members:
            params = built[i][1]
            for name in worlds[i][1]:
                index = jnp.int32(names.index(name))

                def chunk(start: int, keep: int, index=index, params=params) -> dict[str, np.ndarray]:
                    got = jax.device_get(rollout(index, jnp.arange(start, start + size, dtype=jnp.int32), params))
                    trace_steps = {k: np.asarray(v)[:, :keep] for k, v in got.pop("steps").items()}  # [T, keep]
                    active = trace_steps["active"]
                    seen = (trace_steps["goal_in_view"] & active).sum(axis=0) / np.maximum(active.sum(axis=0), 1)
                    return {**{k: np.asarray(v)[:keep] for k, v in got.items()}, "goal_in_view": seen}

                out[i][name] = summarise(in_chunks(episodes, size, chunk))
            done += 1
            if progress is not None:
                progress(done, len(worlds))
    return out


def summarise(e: dict[str, np.ndarray]) -> dict[str, float]:
    """A stand-in's metrics from its episodes' outcomes ([E] each)."""
    from rtmr.core.vector import plans_in_flight

    collision = e["collision"].astype(bool)
    waiting = plans_in_flight(e) > 0  # it ended while a plan was in progress
    return {
        "success": float(e["success"].mean()),
        "collision": float(collision.mean()),
        "collision_waiting": float((collision & waiting).mean()),
        "collision_moving": float((collision & ~waiting).mean()),
        "timeout": float(e["timeout"].mean()),
        "plans": float(e["plans_requested"].mean()),
        "goal_in_view": float(e["goal_in_view"].mean()),
    }


def parse_grid(items: tuple[str, ...] | list[str]) -> list[dict[str, Any]]:
    """``["view_size=8,16", "robot_routes=lanes,floor"]`` -> every combination, in order (the last
    setting varying fastest): [{"view_size": 8, "robot_routes": "lanes"}, ...]."""
    import ast
    import itertools

    axes = []
    for item in items:
        name, sep, values = item.partition("=")
        if not sep or not name.strip() or not values.strip():
            raise ConfigError(f"grid={item!r} is not allowed: a grid axis is NAME=VALUE,VALUE,...")
        parsed = []
        for v in values.split(","):
            try:
                parsed.append(ast.literal_eval(v.strip()))
            except (ValueError, SyntaxError):
                parsed.append(v.strip())
        axes.append((name.strip(), parsed))
    names = [n for n, _ in axes]
    if len(set(names)) != len(names):
        raise ConfigError(f"grid={list(items)!r} is not allowed: each setting may be one axis only")
    return [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in axes))]


def screen(
    env: Annotated[str, tyro.conf.Positional, tyro.conf.arg(metavar="ENV")] = "warehouse",
    options: tuple[str, ...] = (),
    grid: tuple[str, ...] = (),
    delay: int = 20,
    episodes: int = 1024,
    standins: str = "all",
    sight: Literal["state", "view"] = "state",
    json: bool = False,
) -> dict[str, dict[str, float]] | list[dict[str, Any]]:
    """Measure a world (or a grid of worlds) with scripted stand-ins for the paper's methods, no
    training.

    Args:
        env: a registered world the stand-ins can move: Warehouse, Evade (any version) or Glide.
        options: further ``rtmr.make`` settings as NAME=VALUE, e.g. view_size=10 robot_routes=floor.
        grid: settings to vary, NAME=V1,V2,...: every combination is screened (over ``options``),
            e.g. ``--grid view_size=8,16 robot_routes=lanes,floor``; worlds that differ only in
            traced settings share one compile.
        delay: δ, steps.
        episodes: evaluation episodes per stand-in (the protocol's episodes: the same for every row).
        standins: "all" or a comma-separated list of freeze, avoid, fixed-clock-N, timing, one-plan,
            safe-freeze, no-obstacles.
        sight: what the stand-ins' dodge reads: "state", every obstacle (the screens published
            so far), or "view", only those the egocentric image shows (in the gridworlds; at a
            small view the state's dodge turns from robots a learner cannot see).
        json: print JSON instead of a table.

    Returns:
        Without ``grid``: {stand-in: {"success", "collision", "collision_waiting",
        "collision_moving", "timeout", "plans", "goal_in_view"}} (fractions, and plans per
        episode); with it, [{"options": the grid's settings, "standins": that}] per world.
    """
    import time

    from rich.console import Console

    import rtmr
    from rtmr.agents.standins import body_for
    from rtmr.results.report import markdown
    from rtmr.train.config import parse_options
    from rtmr.train.methods import method_label, parse_method

    check_int("delay", delay, 1)
    check_int("episodes", episodes, 1)
    settings = parse_options(list(options))
    cells = parse_grid(grid) if grid else [{}]
    overlap = sorted(set(settings) & {k for c in cells for k in c})
    if overlap:
        raise ConfigError(f"grid and options both set {', '.join(overlap)}: give each setting in one of them")
    name = rtmr.registry.canonical(env)
    for cell in cells:  # refuses an unknown setting before anything runs
        probe, _ = rtmr.make(name, delay=delay, **settings, **cell)
        try:
            body_for(probe, sight)
        except ConfigError as error:
            raise ConfigError(f"env={env!r} is not allowed: {error}") from None
    names = list(STANDINS) if standins == "all" else [s.strip() for s in standins.split(",")]
    for s in names:
        if s not in STANDINS and not s.startswith("fixed-clock-"):
            raise ConfigError(f"standins={s!r} is not allowed: stand-ins are {', '.join(STANDINS)} (or fixed-clock-N)")
        if s.startswith("fixed-clock-"):
            parse_method(s)
    console = Console(stderr=True, log_path=False)
    t0 = time.monotonic()
    report = (lambda done, total: console.log(f"screened {done}/{total} ({time.monotonic() - t0:.0f} s)")) if grid else None
    got = run_worlds([({**settings, **cell}, names) for cell in cells], name, delay, episodes, progress=report,
                     sight=sight)
    results = [{"options": cell, "standins": r} for cell, r in zip(cells, got)]
    if json:
        head = {"env": name, "options": settings, "delay": delay, "episodes": episodes, "sight": sight}
        print(json_lib.dumps({**head, "worlds": results} if grid else {**head, "standins": results[0]["standins"]}))
        return results if grid else results[0]["standins"]
    rows = []
    for entry in results:
        where = [", ".join(f"{k}={v}" for k, v in entry["options"].items())] if grid else []
        for s, r in entry["standins"].items():
            label = LABELS.get(s) or f"{method_label(s)} (stand-in)"
            rows.append([*where, label, f"{100 * r['success']:.1f}", f"{100 * r['collision']:.1f}",
                         f"{100 * r['collision_waiting']:.1f} / {100 * r['collision_moving']:.1f}",
                         f"{100 * r['timeout']:.1f}", f"{r['plans']:.2f}", f"{100 * r['goal_in_view']:.0f}"])
    header = [*(["world"] if grid else []), "stand-in", "success %", "collision %", "… plan in progress / not",
              "time-out %", "plans / ep", "goal in view, % of steps"]
    shown = ", ".join(f"{k}={v!r}" for k, v in settings.items()) or "no options"
    print(markdown(header, rows, [False] * (2 if grid else 1) + [True] * 6,
                   intro=f"{name} ({shown}), δ = {delay}, {episodes} episodes per stand-in, the dodge reading "
                         f"the {sight}, no training."), end="")
    return results if grid else results[0]["standins"]
