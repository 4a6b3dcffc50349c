"""Where a PPO iteration's time goes at Table 3; prints JSON (``docs/performance.md`` reads it).

Each piece of one iteration is jitted on its own at the shapes it has inside the iteration and timed
(best of ``--repeats`` after a warm-up call), with XLA's cost analysis (FLOPs, bytes) beside it:

* rollout, per step of ``num_envs`` environments: the network's forward pass, the environment
  dynamics (``RealTimeEnv.advance``: the gridworld's transition and the wait counter), the
  observation (``observe``: the image with the plan drawn in), one planner call per environment
  (``plan``), and the whole ``VecEnv.step`` with no plan delivered;
* update, per minibatch of ``batch_size`` sequences: the forward pass, the loss's value and gradient
  (forward and backward, including the value recompute of the bootstrap observation and GAE), the
  optimiser step, the shuffle of the collected data, and GAE alone;
* this CPU's matmul peak (a 2048 x 2048 x 2048 product in float32 and bfloat16), to set the achieved
  FLOP/s against.

Per-iteration totals multiply the pieces by how often an iteration runs them; ``sum`` against the
measured whole (``bench/train_throughput.py``) shows what the split leaves out (loop overhead, the
compacted delivery's bookkeeping, fusion across pieces).

Usage:
    python bench/profile_training.py --env warehouse
    python bench/profile_training.py --env warehouse --trace /tmp/rtmr-trace   # + jax.profiler trace
    python bench/profile_training.py --env toymaze --preset smoke --repeats 1   # seconds (the test)
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np


def timed(fn, *args, repeats: int = 5) -> dict:
    """Best wall seconds of the jitted ``fn(*args)`` and XLA's cost analysis of it."""
    compiled = jax.jit(fn).lower(*args).compile()
    jax.block_until_ready(compiled(*args))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t0)
    cost = compiled.cost_analysis()
    cost = cost[0] if isinstance(cost, (list, tuple)) else (cost or {})
    seconds = min(times)
    flops = float(cost.get("flops", 0.0))
    return {
        "seconds": seconds,
        "flops": flops,
        "gflop_per_s": flops / seconds / 1e9 if seconds > 0 else None,
        "bytes_accessed": float(cost.get("bytes accessed", 0.0)),
    }


def matmul_peak(dtype, n: int = 2048, repeats: int = 5) -> float:
    """GFLOP/s of an n x n x n matmul in ``dtype`` (float32 accumulation)."""
    a = jnp.ones((n, n), dtype)
    b = jnp.ones((n, n), dtype)
    t = timed(lambda x, y: jnp.dot(x, y, preferred_element_type=jnp.float32), a, b, repeats=repeats)
    return 2 * n**3 / t["seconds"] / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="warehouse")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--trace", default=None, help="also write a jax.profiler trace of one iteration here")
    parser.add_argument("--preset", default="paper", help="paper (Table 3, the default) or smoke (seconds, for tests)")
    args = parser.parse_args()

    import dataclasses

    from rtmr.train.environment import build_env, resolve_env
    from rtmr.train.methods import parse_method
    from rtmr.train.ppo import PPO, compute_gae, ppo_loss_and_grad
    from rtmr.train.presets import preset

    config = preset(args.preset, env=args.env)
    config = dataclasses.replace(config, env=resolve_env(config.env))
    env, env_params = build_env(config)
    ppo = PPO(env, config)
    cfg = config.ppo
    state = jax.jit(ppo.init)(jax.random.PRNGKey(0), env_params)
    code = parse_method("full").code()
    rollout = jax.jit(lambda s, k: ppo.rollout(s.params, s.env, k, env_params, code))
    _, batch, _ = rollout(state, jax.random.PRNGKey(1))
    batch = jax.block_until_ready(batch)

    B = cfg.num_envs
    steps = config.steps_per_iteration  # environment steps per iteration
    rollout_steps = steps // B  # vectorised steps per iteration
    minibatches = cfg.num_minibatches * cfg.num_updates_per_batch
    r = args.repeats
    ts = state.env
    rt = env  # the RealTimeEnv
    keys = jax.random.split(jax.random.PRNGKey(3), B)
    no_request = jnp.zeros((B,), jnp.int32)  # control 0, no plan bit

    pieces = {}
    pieces["rollout/network_forward"] = (
        timed(lambda p, o: ppo.apply(p, o), state.params, ts.observation, repeats=r),
        rollout_steps,
    )
    pieces["rollout/dynamics"] = (
        timed(lambda k, s, a: jax.vmap(rt.advance, in_axes=(0, 0, 0, None))(k, s, a, env_params),
              keys, ts.state, no_request, repeats=r),
        rollout_steps,
    )
    pieces["rollout/observation"] = (
        timed(lambda s: jax.vmap(rt.observe, in_axes=(0, None))(s, env_params), ts.state, repeats=r),
        rollout_steps,
    )
    plan_one = timed(lambda s: jax.vmap(rt.env.plan, in_axes=(0, None))(s, env_params.env), ts.state.env_state,
                     repeats=r)
    pieces["rollout/planner_per_batch_of_all_envs"] = (plan_one, 0)
    pieces["rollout/vec_step_no_delivery"] = (
        timed(lambda k, s, a: ppo.vec.step(k, s, a, env_params), jax.random.PRNGKey(4), ts.state, no_request,
              repeats=r),
        0,
    )

    mb = jax.tree.map(lambda x: x[: cfg.batch_size], batch)
    grad_fn = jax.jit(lambda p, m: ppo_loss_and_grad(p, ppo.apply, m, cfg, cfg.update_chunk))  # as PPO.update
    pieces["update/network_forward"] = (
        timed(lambda p, o: ppo.apply(p, o), state.params, mb.observation, repeats=r),
        minibatches,
    )
    pieces["update/loss_value_and_grad"] = (timed(grad_fn, state.params, mb, repeats=r), minibatches)
    _, grads = grad_fn(state.params, mb)
    pieces["update/optimizer"] = (
        timed(lambda g, o, p: ppo.optimizer.update(g, o, p), grads, state.opt_state, state.params, repeats=r),
        minibatches,
    )
    perm = jax.random.permutation(jax.random.PRNGKey(5), batch.action.shape[0])
    pieces["update/shuffle"] = (
        timed(lambda b, q: jax.tree.map(lambda x: jnp.take(x, q, axis=0), b), batch, perm, repeats=r),
        cfg.num_updates_per_batch,
    )
    z = jnp.zeros((cfg.unroll_length, cfg.batch_size))
    pieces["update/gae"] = (
        timed(lambda a, b, c, d, e: compute_gae(a, b, c, d, e, cfg.gae_lambda, cfg.discounting),
              z, z, z, z, z[0], repeats=r),
        minibatches,
    )
    whole = max(1, r // 2)
    update = timed(lambda p, o, b, k: ppo.update(p, o, b, k), state.params, state.opt_state, batch,
                   jax.random.PRNGKey(6), repeats=whole)
    few = parse_method("fixed-literal-100000").code()
    whole_rollout_one_plan = timed(lambda s, k: ppo.rollout(s.params, s.env, k, env_params, few), state,
                                   jax.random.PRNGKey(1), repeats=whole)
    whole_rollout = timed(lambda s, k: ppo.rollout(s.params, s.env, k, env_params, code), state,
                          jax.random.PRNGKey(1), repeats=whole)

    per_iteration = {name: t["seconds"] * n for name, (t, n) in pieces.items() if n}
    result = {
        "env": config.env.name,
        "preset": config.preset,
        "device": jax.devices()[0].device_kind,
        "steps_per_iteration": steps,
        "pieces": {name: {**t, "calls_per_iteration": n} for name, (t, n) in pieces.items()},
        "per_iteration_seconds": per_iteration,
        "planner_seconds_per_plan": plan_one["seconds"] / B,
        "whole": {
            "update_seconds": update["seconds"],
            "update_gflop_per_s": update["gflop_per_s"],
            "rollout_seconds_untrained": whole_rollout["seconds"],
            "rollout_seconds_one_plan_per_episode": whole_rollout_one_plan["seconds"],
        },
        "matmul_peak_gflop_per_s": {"float32": matmul_peak(jnp.float32), "bfloat16": matmul_peak(jnp.bfloat16)},
    }
    if args.trace:
        iteration = jax.jit(lambda s: ppo.iteration(s, env_params, code))
        jax.block_until_ready(iteration(state))
        with jax.profiler.trace(args.trace):
            jax.block_until_ready(iteration(state))
        result["trace"] = args.trace
    print(json.dumps(result, indent=2, default=lambda x: float(np.asarray(x))))


if __name__ == "__main__":
    main()
