"""Success, collision and time-out rates of a scripted policy: ``python -m rtmr.agents.measure``.

Runs ``episodes`` environments side by side until each one's first episode has ended
(``rtmr.core.vector.run_first_episodes``), so every episode counts once and none is cut short.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import jax

POLICIES = ("random", "heuristic")


def policy_fn(name: str, env: Any) -> Callable[[jax.Array, Any, Any], jax.Array]:
    """A batched policy ``(keys [B], states, observations) -> [B] int32`` for ``name``."""
    from rtmr.agents.scripted import heuristic_policy, random_policy

    if name == "random":
        return jax.vmap(lambda key, state, obs: random_policy(key, env.num_actions))
    if name == "heuristic":
        return jax.vmap(lambda key, state, obs: heuristic_policy(key, state, env.n_control))
    raise ValueError(f"policy={name!r} is not allowed: policy must be one of {', '.join(POLICIES)}")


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

    from rtmr.core.vector import run_first_episodes

    rt_env, params = rtmr.make(env, delay=delay)
    horizon = int(params.env.horizon)
    fn = policy_fn(policy, rt_env)
    act = lambda key, states, obs: fn(jax.random.split(key, episodes), states, obs)  # noqa: E731
    run = jax.jit(lambda key: run_first_episodes(rt_env, act, key, params, episodes, horizon))
    out = jax.device_get(run(jax.random.key(seed)))
    out["ended"] = out.pop("done")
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
