"""Throughput of the gridworlds at training batch size; prints one JSON line per environment.

For each environment, with ``VecEnv`` at ``--batch`` environments and uniformly random controls:

* ``bare_steps_per_s``: the unwrapped environment (transition, autoreset, observation);
* ``realtime_steps_per_s``: under the real-time wrapper, requesting a plan with probability
  ``--request-prob`` per step (0.006: about 3 deliveries per 500 steps per environment, like
  the heuristic agent), so the planner runs at a realistic rate;
* ``observe_steps_per_s``: the observation (with the plans drawn in) alone.

Rates are environment steps per second (batch × steps / seconds). Each timed program is compiled
and run once before it is timed.

    JAX_PLATFORMS=cpu python bench/env_throughput.py [--steps 64] [--batch 512] [--envs Warehouse-v0 Evade-v0]
        [--plan-chunk 2] [--request-prob 0.006] [--delay 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax
import jax.numpy as jnp


def _timed(fn, *args, repeats: int = 1):
    jax.block_until_ready(fn(*args))  # compile and warm up
    start = time.perf_counter()
    for _ in range(repeats):
        out = fn(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - start) / repeats, out


def bench(name: str, batch: int, steps: int, request_prob: float, delay: int, plan_chunk: int = 8) -> dict:
    import rtmr
    from rtmr.core.vector import VecEnv

    rt_env, params = rtmr.make(name, delay=delay, plan_chunk=plan_chunk)
    env = rt_env.env
    n_control = rt_env.n_control

    def rollout(vec, env_params, with_requests):
        def run(key):
            ts = vec.reset(jax.random.fold_in(key, 0), env_params)

            def body(ts, k):
                k_control, k_request, k_step = jax.random.split(k, 3)
                action = jax.random.randint(k_control, (batch,), 0, n_control)
                if with_requests:
                    action += n_control * (jax.random.uniform(k_request, (batch,)) < request_prob)
                ts = vec.step(k_step, ts.state, action, env_params)
                return ts, ts.metrics.get("plans_delivered", jnp.zeros((batch,)))

            ts, delivered = jax.lax.scan(body, ts, jax.random.split(key, steps))
            return ts, delivered

        return jax.jit(run)

    key = jax.random.key(0)
    bare_s, _ = _timed(rollout(VecEnv(env, batch), params.env, False), key)
    rt_run = rollout(VecEnv(rt_env, batch), params, True)
    rt_s, (ts, _) = _timed(rt_run, key)
    requested = float(jnp.mean(ts.state.plans_requested))
    steps_taken = float(jnp.mean(ts.state.t))

    observe = jax.jit(lambda states: jax.vmap(rt_env.observe, in_axes=(0, None))(states, params))
    obs_s, _ = _timed(observe, ts.state, repeats=steps)
    plan_count = float(jnp.mean(ts.state.plan.count))
    return {
        "env": env.name,
        "batch": batch,
        "steps": steps,
        "bare_steps_per_s": round(batch * steps / bare_s),
        "realtime_steps_per_s": round(batch * steps / rt_s),
        "observe_steps_per_s": round(batch / obs_s),
        "requests_per_500_steps": round(500 * requested / max(steps_taken, 1.0), 2),
        "mean_plan_waypoints_in_final_states": round(plan_count, 1),
        "delay": delay,
        "plan_chunk": plan_chunk,
        "device": jax.devices()[0].platform,
        "cpu_count": __import__("os").cpu_count(),
        "machine": platform.processor() or platform.machine(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["Warehouse-v0", "Evade-v0"])
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--steps", type=int, default=64, help="steps per timed rollout")
    parser.add_argument("--request-prob", type=float, default=0.006)
    parser.add_argument("--delay", type=int, default=2)
    parser.add_argument("--plan-chunk", type=int, default=2, help="the wrapper's plans per compacted batch")
    args = parser.parse_args()
    for name in args.envs:
        result = bench(name, args.batch, args.steps, args.request_prob, args.delay, args.plan_chunk)
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
