"""Cost of a batched real-time step with the planner, by how many plans are delivered.

Prints JSON. Scenarios at batch B (default 512), on an S x S maze (default 80, the Warehouse and
Evade planning grid size), δ = 2 unless said:

  no_requests       the agent never requests: the planner never runs
  request_every_step  a request on every step, so with δ > 1 nothing is ever delivered
  realistic         requests at a rate giving about 3 deliveries per environment per 500 steps
  plan_every_step   the obvious design, for comparison: a vmapped lax.cond computes a plan for
                    every environment on every step (both branches run under vmap)

Usage: python bench/planner.py [--size 80] [--batch 512] [--steps 100] [--steps-plan-every-step 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.interface import Environment
from rtmr.core.realtime import RealTimeEnv
from rtmr.core.vector import VecEnv
from rtmr.envs.toy_maze import ToyMaze


def random_layout(size: int, density: float, seed: int) -> tuple[str, ...]:
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((size, size)) < density, "#", ".")
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = "#"
    grid[1:4, 1:4] = "."
    grid[-4:-1, -4:-1] = "."
    grid[1, 1], grid[-2, -2] = "A", "G"
    return tuple("".join(r) for r in grid)


class _PlanEveryStep:
    """The real-time env without its batched delivery: VecEnv then vmaps the lax.cond step."""

    def __init__(self, env: RealTimeEnv):
        self._env = env
        self.num_actions = env.num_actions

    def __getattr__(self, name):
        return getattr(self._env, name)

    def batch_transition(self, keys, states, actions, params):
        """The ``Environment`` default (vmap of the lax.cond ``transition``), not the compacted one."""
        return Environment.batch_transition(self, keys, states, actions, params)


def time_scenario(vec, params, policy, steps: int, batch: int) -> dict:
    def body(carry, key):
        ts, = carry
        key_act, key_step = jax.random.split(key)
        action = policy(key_act, ts.state)
        new = vec.step(key_step, ts.state, action, params)
        delivered = jnp.sum(new.metrics["plans_delivered"] > ts.state.plans_delivered)
        return (new,), delivered

    @jax.jit
    def run(ts, key):
        (ts,), delivered = jax.lax.scan(body, (ts,), jax.random.split(key, steps))
        return ts, delivered.sum()

    ts = vec.reset(jax.random.key(0), params)
    t0 = time.perf_counter()
    ts, _ = jax.block_until_ready(run(ts, jax.random.key(1)))  # compile + warm up
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, delivered = jax.block_until_ready(run(ts, jax.random.key(2)))
    elapsed = time.perf_counter() - t0
    return {
        "ms_per_step": 1000 * elapsed / steps,
        "env_steps_per_s": steps * batch / elapsed,
        "compile_and_first_run_s": compile_s,
        "deliveries_per_env_per_500_steps": float(delivered) / batch * 500 / steps,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=80)
    ap.add_argument("--batch", type=int, default=512)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--steps-plan-every-step", type=int, default=10, help="steps timed for the slow comparison")
    ap.add_argument("--delay", type=int, default=2)
    ap.add_argument("--density", type=float, default=0.2)
    args = ap.parse_args()

    maze = ToyMaze(random_layout(args.size, args.density, 0), plan_capacity=4 * args.size)
    env = RealTimeEnv(maze)
    params = env.default_params(delay=args.delay).replace(env=maze.default_params(horizon=500))
    n = env.n_control
    rate = 3.0 / 500.0

    def stay(key, state):
        return jnp.full((args.batch,), 4, jnp.int32)

    def every(key, state):
        return jnp.full((args.batch,), 4 + n, jnp.int32)

    def realistic(key, state):
        bit = (jax.random.uniform(key, (args.batch,)) < rate) & (state.wait == 0)
        return 4 + n * bit.astype(jnp.int32)

    scenarios = {
        "no_requests": (VecEnv(env, args.batch), stay),
        "request_every_step": (VecEnv(env, args.batch), every),
        "realistic": (VecEnv(env, args.batch), realistic),
        "plan_every_step": (VecEnv(_PlanEveryStep(env), args.batch), stay),
    }
    results = {}
    for name, (vec, policy) in scenarios.items():
        steps = args.steps_plan_every_step if name == "plan_every_step" else args.steps
        results[name] = time_scenario(vec, params, policy, steps, args.batch)
        results[name]["steps_timed"] = steps
    base = results["no_requests"]["ms_per_step"]
    for r in results.values():
        r["relative_to_no_requests"] = r["ms_per_step"] / base
    print(json.dumps({
        "benchmark": "planner",
        "grid": f"{args.size}x{args.size}",
        "batch": args.batch,
        "delay": args.delay,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, jax on {jax.devices()[0].platform}",
        "jax": jax.__version__,
        "results": results,
    }, indent=2))


if __name__ == "__main__":
    main()
