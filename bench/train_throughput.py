"""Training throughput at the paper's PPO hyperparameters; prints JSON.

One PPO iteration (65,536 environment steps at Table 3) is timed in its two halves, each jitted on
its own: the rollout (policy + environment + method, ``PPO.rollout``) and the update (4 passes of 8
minibatches, ``PPO.update``). Reported: steps per second of each half and of the whole iteration,
and compile times.

The rollout's cost depends on how often the policy asks for plans (each delivery runs the planner).
The untrained policy requests on about half of its steps; a trained one a few times per episode.
So the rollout is timed twice: with the untrained policy (``method``, default full) and with the
plan bit scheduled to one request per episode (``fixed-literal-100000``: a request at t = 0 only),
which is closer to a trained agent's 2-4 plans per episode. A third rollout never asks
(``never``): the difference to it is the share of an iteration that planning takes
(``planning_share_of_iteration``, and ``..._one_plan_per_episode``).

Usage:
    python bench/train_throughput.py                       # ToyMaze-v0
    python bench/train_throughput.py --env warehouse
    python bench/train_throughput.py --env glide                                 # MPPI's share of an iteration
    python bench/train_throughput.py --env warehouse --conv 32,4,4 32,3,2 --hidden 256 --repeats 2
    python bench/compare.py --rev HEAD --this-extra "--planner bfs-host" -- --env warehouse   # host BFS vs XLA BFS
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time

import jax
import jax.numpy as jnp


def _timed(fn, *args, repeats: int):
    """(output, compile seconds, best run seconds) of a jitted ``fn``."""
    t0 = time.perf_counter()
    compiled = fn.lower(*args).compile()
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t0)
    return out, compile_s, min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="toymaze")
    parser.add_argument("--method", default="full")
    parser.add_argument("--conv", nargs="+", default=None, help="layers as FEATURES,KERNEL,STRIDE")
    parser.add_argument("--hidden", type=int, default=None)
    parser.add_argument("--separate", action="store_true", help="separate policy and value torsos")
    parser.add_argument("--num-envs", type=int, default=None)
    parser.add_argument("--update-chunk", type=int, default=None, help="PPOConfig.update_chunk (sequences)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--planner", default=None, help="a registered planner (bfs, bfs-host) or package.module:Name")
    args = parser.parse_args()

    from rtmr.train.config import NetworkConfig, PPOConfig, TrainConfig
    from rtmr.train.environment import build_env, resolve_env
    from rtmr.train.methods import parse_method
    from rtmr.train.networks import count_params
    from rtmr.train.ppo import PPO
    from rtmr.train.presets import preset

    config = preset("paper", env=args.env)
    network = config.network
    if args.conv:
        network = dataclasses.replace(network, conv=tuple(tuple(int(v) for v in c.split(",")) for c in args.conv))
    if args.hidden:
        network = dataclasses.replace(network, hidden=args.hidden)
    if args.separate:
        network = dataclasses.replace(network, shared=False)
    ppo_config = config.ppo if args.num_envs is None else dataclasses.replace(config.ppo, num_envs=args.num_envs)
    if args.update_chunk is not None:
        ppo_config = dataclasses.replace(ppo_config, update_chunk=args.update_chunk)
    env_config = config.env if args.planner is None else dataclasses.replace(
        config.env, options={**config.env.options, "planner": args.planner})
    config = dataclasses.replace(
        config, env=resolve_env(env_config), network=network, ppo=ppo_config, method=args.method
    )
    assert isinstance(config, TrainConfig) and isinstance(config.ppo, PPOConfig) and isinstance(network, NetworkConfig)
    env, params = build_env(config)
    results = {
        "env": config.env.name,
        "planner": env.planner.name,
        "device": jax.devices()[0].device_kind,
        "cpu_count": __import__("os").cpu_count(),
        "machine": platform.machine(),
        "network": dataclasses.asdict(network),
        "hyperparameters": dataclasses.asdict(config.ppo),
        "steps_per_iteration": config.steps_per_iteration,
    }

    def rollout_fn(method: str):
        ppo = PPO(env, config)
        state = jax.jit(ppo.init)(jax.random.PRNGKey(0), params)
        code = parse_method(method).code()

        @jax.jit
        def rollout(state, key):
            timestep, batch, stats = ppo.rollout(state.params, state.env, key, params, code)
            return timestep, batch, stats

        return ppo, state, rollout

    ppo, state, rollout = rollout_fn(args.method)
    results["parameters"] = count_params(state.params)
    (_, batch, stats), rollout_compile, rollout_time = _timed(rollout, state, jax.random.PRNGKey(1), repeats=args.repeats)
    update = jax.jit(ppo.update)
    _, update_compile, update_time = _timed(update, state.params, state.opt_state, batch, jax.random.PRNGKey(2),
                                            repeats=args.repeats)
    spi = config.steps_per_iteration
    results.update(
        {
            "rollout_steps_per_s": spi / rollout_time,
            "rollout_plans_per_episode": float(stats["plans_requested"]) / max(float(stats["episodes"]), 1.0)
            if float(stats["episodes"]) > 0 else None,
            "update_steps_per_s": spi / update_time,
            "iteration_steps_per_s": spi / (rollout_time + update_time),
            "rollout_compile_s": rollout_compile,
            "update_compile_s": update_compile,
        }
    )
    _, _, few_rollout = rollout_fn("fixed-literal-100000")
    _, few_compile, few_time = _timed(few_rollout, state, jax.random.PRNGKey(1), repeats=args.repeats)
    results["rollout_steps_per_s_one_plan_per_episode"] = spi / few_time
    results["iteration_steps_per_s_one_plan_per_episode"] = spi / (few_time + update_time)
    results["hours_per_paper_seed_one_plan_per_episode"] = 50_000_000 / results["iteration_steps_per_s_one_plan_per_episode"] / 3600
    # the planner's share of an iteration: the same rollout with the plan bit always 0 (``never``)
    # plans nothing, so the difference is the planning (and the plan drawing that comes with it)
    _, _, none_rollout = rollout_fn("never")
    _, _, none_time = _timed(none_rollout, state, jax.random.PRNGKey(1), repeats=args.repeats)
    results["rollout_steps_per_s_no_plans"] = spi / none_time
    results["planning_share_of_iteration"] = max(rollout_time - none_time, 0.0) / (rollout_time + update_time)
    results["planning_share_of_iteration_one_plan_per_episode"] = max(few_time - none_time, 0.0) / (few_time + update_time)
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    jnp.zeros(())  # initialise the backend before timing
    main()
