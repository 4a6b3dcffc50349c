"""Success, collision and time-out rates of a scripted policy: ``python -m rtmr.agents.measure``.

Runs ``episodes`` environments side by side until each one's first episode has ended
(``rtmr.core.vector.run_first_episodes``), so every episode counts once and none is cut short.

``stay`` never moves and never plans: with ``--horizon 20`` its collision rate is the chance that an
agent standing where an episode starts is hit within 20 steps, as it would be while it waits for
a plan at δ = 20 (how dangerous waiting is in a world: ``docs/environments.md``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import jax

from rtmr.agents.scripted import SCRIPTED, scripted_policy
from rtmr.core.validation import ConfigError
from rtmr.train.config import parse_options


def policy_fn(name: str, env: Any, params: Any = None) -> Callable[[jax.Array, Any, Any], jax.Array]:
    """A batched policy ``(keys [B], states, observations) -> [B] int32`` for ``name``
    (``rtmr.agents.scripted.SCRIPTED``; ``params``, the wrapper's, for ``standin``)."""
    return jax.vmap(scripted_policy(name, env, params))


def measure(env: str = "warehouse", policy: str = "heuristic", episodes: int = 512, delay: int = 2, seed: int = 0,
            horizon: int | None = None, options: tuple[str, ...] = ()) -> dict:
    """Run ``episodes`` episodes of a scripted policy and print the mean metrics as JSON.

    Args:
        env: registered environment name (``warehouse``, ``evade``, ...).
        policy: ``random``, ``heuristic``, ``stay`` or ``standin`` (``rtmr.agents.scripted.scripted_policy``).
        episodes: number of episodes (one per parallel environment).
        delay: planning delay δ in steps.
        seed: random seed.
        horizon: episode length limit (default: the environment's).
        options: further ``rtmr.make`` settings as NAME=VALUE, e.g. robot_routes=floor.
    """
    import rtmr

    from rtmr.core.vector import run_first_episodes

    if policy not in SCRIPTED:
        scripted_policy(policy, None)  # refuses it, naming the policies, before anything is built
    overrides = parse_options(list(options))
    settings = overrides | ({} if horizon is None else {"horizon": horizon})
    rt_env, params = rtmr.make(env, delay=delay, **settings)
    horizon = int(params.env.horizon)
    fn = policy_fn(policy, rt_env, params)
    act = lambda key, states, obs: fn(jax.random.split(key, episodes), states, obs)  # noqa: E731
    run = jax.jit(lambda key: run_first_episodes(rt_env, act, key, params, episodes, horizon))
    out = jax.device_get(run(jax.random.key(seed)))
    out["ended"] = out.pop("done")
    result = {
        "env": rt_env.name,
        "policy": policy,
        "delay": delay,
        "episodes": episodes,
        "horizon": horizon,
        "options": overrides,
        **{k: round(float(v.mean()), 4) for k, v in out.items()},
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    import tyro

    try:
        tyro.cli(measure)
    except ConfigError as err:
        raise SystemExit(f"rtmr.agents.measure: error: {err}") from None
