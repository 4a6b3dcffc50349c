"""Cost of one plan f(s) on real states of any environment (Warehouse / Evade: the newest
versions; Glide: its MPPI); prints JSON.

The planner runs on delivery, ``plan_chunk`` plans at a time (``rtmr.core.batching.map_where``),
so it is timed as ``jax.vmap(env.plan)`` over chunks of 1, 2 and 4 freshly reset states (the
goal's start distance, as at a first request), best of ``--repeats`` passes over ``--states``
states; for the gridworlds ``bfs_ms_per_plan`` is the breadth-first search alone
(``bfs_distances`` to the goal) on the same grids; a planner that reports its work adds
``work_per_plan``.

To compare two trees, run it in each (``PYTHONPATH=OTHER_TREE python bench/plan_cost.py``), one
after the other on an otherwise idle machine.

    python bench/plan_cost.py --env warehouse
    python bench/plan_cost.py --env warehouse --planner bfs-host    # the host BFS, one callback per chunk
    python bench/plan_cost.py --env glide --options plan_samples=512  # MPPI, twice the samples
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp

import rtmr
from rtmr.core.planner import bfs_distances
from rtmr.versions import NEWEST


def best_ms_per_plan(fn, chunks, plans: int, repeats: int) -> float:
    for c in chunks:  # compile and warm up
        jax.block_until_ready(fn(*c))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for c in chunks:
            jax.block_until_ready(fn(*c))
        best = min(best, (time.perf_counter() - t0) / plans)
    return 1000 * best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="warehouse", help="warehouse, evade (their newest versions) or any registered name")
    ap.add_argument("--options", nargs="*", default=[], help="environment settings as NAME=VALUE")
    ap.add_argument("--states", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--chunks", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--planner", default=None, help="a registered planner (bfs, bfs-host) or package.module:Name")
    args = ap.parse_args()

    from rtmr.train.config import parse_options

    settings = parse_options(list(args.options))
    if args.planner is not None:
        settings["planner"] = args.planner
    env, params = rtmr.make(NEWEST.get(args.env, args.env), delay=20, **settings)
    world = env.env
    gridworld = hasattr(world, "plan_grid")
    states = [env.reset(jax.random.key(i), params).state.env_state for i in range(args.states)]
    batch = jax.tree.map(lambda *x: jnp.stack(x), *states)
    grids = jax.vmap(lambda s: world.plan_grid(s, params.env))(batch) if gridworld else None
    planner = env.planner
    if planner.plan_batch is not None:  # a host planner: one callback for the chunk, as in a batched step
        def plan_chunk(s):
            size = jax.tree.leaves(s)[0].shape[0]
            empty = jax.tree.map(lambda x: jnp.broadcast_to(x, (size, *x.shape)), world.empty_plan())
            return planner.plan_batch(world, s, params.env, jnp.ones((size,), bool), empty)

        plan = jax.jit(plan_chunk)
    else:
        plan = jax.jit(jax.vmap(lambda s: planner.plan(world, s, params.env)))
    bfs = jax.jit(jax.vmap(bfs_distances))
    rows = []
    for size in args.chunks:
        n = args.states // size
        parts = [jax.tree.map(lambda x, i=i: x[i * size:(i + 1) * size], batch) for i in range(n)]
        row = {"plans_per_call": size,
               "plan_ms_per_plan": best_ms_per_plan(plan, [(p,) for p in parts], n * size, args.repeats)}
        if gridworld:
            grid_parts = [jax.tree.map(lambda x, i=i: x[i * size:(i + 1) * size], grids) for i in range(n)]
            row["bfs_ms_per_plan"] = best_ms_per_plan(bfs, grid_parts, n * size, args.repeats)
        rows.append(row)
    work = getattr(planner, "work", None)
    work_per_plan = (float(jnp.mean(jax.vmap(lambda s: work(world, s, params.env))(batch)))
                     if callable(work) else None)
    print(json.dumps({
        "benchmark": "plan_cost",
        "env": world.__class__.__name__,
        "planner": planner.name,
        "options": settings,
        "grid": list(grids[0].shape[1:]) if gridworld else None,
        "work_per_plan": work_per_plan,
        "states": args.states,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, jax {jax.__version__} on {jax.devices()[0].platform}",
        "rows": rows,
    }, indent=2))


if __name__ == "__main__":
    main()
