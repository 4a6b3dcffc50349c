"""Scripted policies shared by the demo, the renderer and the baselines (their control rules:
``rtmr.agents.control``).

Policies are pure, jittable functions of a key and one (unbatched) environment's state or
observation, returning a joint action ``a = a^c + n_control * a^p``; ``jax.vmap`` them for a batch.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from rtmr.agents.control import follow_plan_control
from rtmr.core.interface import STAY
from rtmr.core.realtime import RealTimeState


def random_policy(key: jax.Array, num_actions: int = 10, request_prob: float | jax.Array | None = None) -> jax.Array:
    """A uniformly random joint action.

    Args:
        key: randomness.
        num_actions: size of the joint action space (``2 * n_control`` under the wrapper).
        request_prob: None draws uniformly over all joint actions (a request half of the time
            under the wrapper); a number draws the control uniformly and requests with this
            probability.

    Returns:
        [] int32 joint action ``a^c + n_control * a^p``.
    """
    if request_prob is None:
        return jax.random.randint(key, (), 0, num_actions, jnp.int32)
    key_control, key_request = jax.random.split(key)
    n_control = num_actions // 2
    control = jax.random.randint(key_control, (), 0, n_control, jnp.int32)
    request = jax.random.uniform(key_request) < request_prob
    return (control + n_control * request).astype(jnp.int32)


def heuristic_policy(
    key: jax.Array,
    state: RealTimeState,
    n_control: int = 5,
    max_plan_age: int = 24,
    reach: float = 0.5,
) -> jax.Array:
    """Request, wait, follow: the scripted planning agent ("Freeze While Planning").

    It requests a plan when none is in progress and it has none, its plan is finished (the agent
    stands on the last waypoint) or its plan is stale (delivered ``max_plan_age`` steps ago or
    more). While a plan is being computed (w > 0) it stays; otherwise it follows its plan with
    ``follow_plan_control`` (also on the step it requests). It reads only the agent's position
    and the wrapper's plan and wait counter from the state.

    Args:
        key: unused (the policy is deterministic); kept for the common policy signature.
        state: the real-time state of one environment whose ``env_state.agent`` is [2] int32.
        n_control: number of control actions (5).
        max_plan_age: steps after which a delivered plan counts as stale (static or traced).
        reach: distance under which a waypoint counts as reached.

    Returns:
        [] int32 joint action ``a^c + n_control * a^p``.
    """
    del key
    plan = state.plan
    position = state.env_state.agent.astype(jnp.float32)
    waiting = state.wait > 0
    last = plan.waypoints[jnp.maximum(plan.count - 1, 0)]
    finished = jnp.sum((last - position) ** 2) <= reach**2
    stale = state.plan_age >= max_plan_age
    request = ~waiting & (plan.is_empty | finished | stale)
    control = jnp.where(waiting, STAY, follow_plan_control(plan, position, reach))
    return (control + n_control * request).astype(jnp.int32)


#: The scripted policies by name (``scripted_policy``), for ``rtmr render`` and ``rtmr.agents.measure``.
SCRIPTED = ("random", "heuristic", "stay", "standin")


def scripted_policy(name: str, env, params=None) -> Callable[[jax.Array, RealTimeState, jax.Array], jax.Array]:
    """The scripted policy ``name`` of ``SCRIPTED`` for the real-time ``env``, as ``(key, state,
    observation) -> action`` for one unbatched environment (``jax.vmap`` it for a batch):
    ``random`` joint actions, the ``heuristic`` planning agent, ``stay``, which never moves
    and never plans (how often a waiting agent is hit: ``rtmr.agents.measure``), or ``standin``,
    ``rtmr screen``'s learned-timing stand-in (``rtmr.agents.standins.base_rule``: it moves while
    waiting, dodges, and drives Glide's point mass too), which reads ``params`` (the wrapper's).
    """
    from rtmr.core.validation import ConfigError

    if name == "random":
        return lambda key, state, observation: random_policy(key, env.num_actions)
    if name == "heuristic":
        return lambda key, state, observation: heuristic_policy(key, state, env.n_control)
    if name == "stay":
        stay = env.env.stay_action
        if stay is None:
            raise ConfigError(f"policy=stay is not allowed on {env.env.name}: it declares no stay_action")
        return lambda key, state, observation: jnp.int32(stay)
    if name == "standin":
        from rtmr.agents.standins import base_rule

        if params is None:
            raise ConfigError("policy=standin needs the environment's params (scripted_policy(name, env, params))")
        rule = base_rule(env)
        return lambda key, state, observation: rule(key, state, observation, params.env)
    raise ConfigError(f"policy={name!r} is not allowed: policy must be one of {', '.join(SCRIPTED)}")
