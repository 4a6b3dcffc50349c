"""Success, collision and time-out rates of a scripted policy: ``python -m rtmr.agents.measure``.

Runs ``episodes`` environments side by side (``rtmr.core.vector.VecEnv``) for one horizon and
reports each environment's first episode, so every episode counts once and none is cut short.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

POLICIES = ("random", "heuristic")


def policy_fn(name: str, env: Any) -> Callable[[jax.Array, Any, Any], jax.Array]:
    """A batched policy ``(keys [B], states, observations) -> [B] int32`` for ``name``."""
    from rtmr.agents.scripted import heuristic_policy, random_policy

    if name == "random":
        return jax.vmap(lambda key, state, obs: random_policy(key, env.num_actions))
    if name == "heuristic":
        return jax.vmap(lambda key, state, obs: heuristic_policy(key, state, env.n_control))
    raise ValueError(f"policy={name!r} is not allowed: policy must be one of {', '.join(POLICIES)}")


def run_first_episodes(env: Any, params: Any, policy: Callable, num_envs: int, steps: int, key: jax.Array) -> dict:
    """Metrics of the first episode of each of ``num_envs`` environments ([num_envs] arrays)."""
    from rtmr.core.vector import VecEnv

    vec = VecEnv(env, num_envs)
    key_reset, key_run = jax.random.split(key)
    ts = vec.reset(key_reset, params)
    first = jax.tree.map(jnp.zeros_like, ts.metrics)
    ended = jnp.zeros((num_envs,), bool)

    def body(carry, step_key):
        ts, first, ended = carry
        key_policy, key_step = jax.random.split(step_key)
        action = policy(jax.random.split(key_policy, num_envs), ts.state, ts.observation)
        ts = vec.step(key_step, ts.state, action, params)
        new = ts.done & ~ended
        first = jax.tree.map(lambda f, m: jnp.where(new, m, f), first, ts.metrics)
        return (ts, first, ended | ts.done), None

    (ts, first, ended), _ = jax.lax.scan(body, (ts, first, ended), jax.random.split(key_run, steps))
    return {**first, "ended": ended.astype(jnp.float32)}


def measure(env: str = "warehouse", policy: str = "heuristic", episodes: int = 512, delay: int = 2, seed: int = 0) -> dict:
    """Run ``episodes`` episodes of a scripted policy and print the mean metrics as JSON.

    Args:
        env: registered environment name (``warehouse``, ``evade``, ...).
        policy: ``random`` or ``heuristic``.
        episodes: number of episodes (one per parallel environment).
        delay: planning delay δ in steps.
        seed: random seed.
    """
    import rtmr

    rt_env, params = rtmr.make(env, delay=delay)
    horizon = int(params.env.horizon)
    fn = policy_fn(policy, rt_env)
    run = jax.jit(lambda key: run_first_episodes(rt_env, params, fn, episodes, horizon, key))
    out = jax.device_get(run(jax.random.key(seed)))
    result = {
        "env": rt_env.name,
        "policy": policy,
        "delay": delay,
        "episodes": episodes,
        **{k: round(float(v.mean()), 4) for k, v in out.items()},
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    import tyro

    tyro.cli(measure)
