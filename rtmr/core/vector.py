"""A batch of environments stepped together, with automatic reset.

``VecEnv`` is what trainers and evaluators drive. A step runs, for a batch of B environments:

1. the batched transition (for the real-time wrapper: plans computed only where delivered);
2. a reset of the environments whose episode ended, computed only for those (``map_where``), so
   a costly start-state generator is not on the hot path of every step;
3. the observation of every (possibly new) state.

Keys: ``step(key, ...)`` splits ``key`` into ``[2, B]`` keys, row 0 for the transitions and
row 1 for the resets, so a Python loop over single environments can reproduce a batch exactly.

``run_episodes`` is the one episode runner (E episodes to their ends, metrics read where each
ended), with two key schedules: ``stream_keys`` and ``episode_keys``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from rtmr.core.batching import map_where
from rtmr.core.interface import Environment, TimeStep
from rtmr.core.validation import check_int


class VecEnv:
    """B copies of ``env`` sharing ``params``; every array in its states has a leading [B]."""

    def __init__(self, env: Environment, num_envs: int, reset_chunk: int = 8):
        check_int("num_envs", num_envs, 1)
        check_int("reset_chunk", reset_chunk, 1)
        self.env = env
        self.num_envs = num_envs
        self.reset_chunk = reset_chunk

    @property
    def num_actions(self) -> int:
        return self.env.num_actions

    def reset(self, key: jax.Array, params: Any) -> TimeStep:
        keys = jax.random.split(key, self.num_envs)
        return jax.vmap(self.env.reset, in_axes=(0, None))(keys, params)

    def step(self, key: jax.Array, state: Any, action: jax.Array, params: Any) -> TimeStep:
        """Step every environment; finished ones restart. Returns a TimeStep with leading [B]."""
        keys = jax.random.split(key, (2, self.num_envs))
        tr = self.env.batch_transition(keys[0], state, action, params)
        metrics = jax.vmap(self.env.metrics)(tr.state)
        done = jnp.logical_or(tr.terminated, tr.truncated)
        state = map_where(lambda k: self.env.init(k, params), done, keys[1], tr.state, self.reset_chunk)
        observation = jax.vmap(self.env.observe, in_axes=(0, None))(state, params)
        return TimeStep(
            state=state,
            observation=observation,
            reward=tr.reward,
            terminated=tr.terminated,
            truncated=tr.truncated,
            metrics=metrics,
        )


class KeySchedule(NamedTuple):
    """Where an episode runner's randomness comes from (``stream_keys`` or ``episode_keys``).

    Attributes:
        reset: [E] keys of the episodes' start states.
        carry: state of the schedule carried from step to step (a key, or a dummy).
        at: ``at(t, carry) -> (act_key, env_keys [E], carry)``: the policy's key(s) and the
            transitions' keys at step ``t``.
    """

    reset: jax.Array
    carry: jax.Array
    at: Callable[[jax.Array, jax.Array], tuple[jax.Array, jax.Array, jax.Array]]


def stream_keys(key: jax.Array, num_episodes: int) -> KeySchedule:
    """One key stream, split on every step; the policy gets one key per step (the trainer's
    evaluation and ``rtmr.agents.measure``). The same keys as ``VecEnv`` driven by that stream."""
    key_reset, key_run = jax.random.split(key)

    def at(t, key):
        key, key_act, key_env = jax.random.split(key, 3)
        return key_act, jax.random.split(key_env, (2, num_episodes))[0], key

    return KeySchedule(jax.random.split(key_reset, num_episodes), key_run, at)


def episode_keys(root: jax.Array, episode_ids: jax.Array) -> KeySchedule:
    """Keys that belong to an episode and a step (the evaluation protocol, ``rtmr.eval.evaluate``):
    episode ``i`` starts from ``fold_in(reset_root, i)`` and at step ``t`` moves with
    ``fold_in(fold_in(step_root, i), t)``; the policy gets one key per episode,
    ``fold_in(fold_in(act_root, i), t)``. Any policy meets the same start states."""
    reset_root, step_root, act_root = jax.random.split(root, 3)
    fold = lambda r, t: jax.vmap(lambda i: jax.random.fold_in(jax.random.fold_in(r, i), t))(episode_ids)  # noqa: E731

    def at(t, carry):
        return fold(act_root, t), fold(step_root, t), carry

    reset = jax.vmap(lambda i: jax.random.fold_in(reset_root, i))(episode_ids)
    return KeySchedule(reset, jnp.zeros((), jnp.int32), at)


def run_episodes(
    env: Any,
    act: Callable[[jax.Array, Any, Any], jax.Array],
    params: Any,
    keys: KeySchedule,
    max_steps: int,
    trace: Callable[..., dict[str, jax.Array]] | None = None,
) -> dict[str, jax.Array]:
    """Run E episodes, one per slot, each to its end, and read its metrics on the step it ended
    (pure; jit it). The one episode runner: training-time evaluation, the evaluation protocol,
    behaviour analysis and the scripted-agent measurement all run episodes with it.

    A finished episode keeps stepping with its results frozen, and asks for no more plans. Without
    ``trace`` the loop stops as soon as every episode has ended (``lax.while_loop``).

    Args:
        env: the real-time environment (``init``, ``observe``, ``batch_transition``, ``metrics``).
        act: ``act(act_key, states [E], observations [E]) -> joint actions [E]`` (any method
            applied); ``act_key`` is what ``keys.at`` gives: one key or [E] keys.
        params: params (δ as evaluated).
        keys: the key schedule (``stream_keys``, ``episode_keys``).
        max_steps: most steps (static).
        trace: ``trace(act_key, states, observations, actions, transition) -> {name: [E]}``: also
            return ``"steps"``, those fields at every step, [max_steps, E], with ``active`` [T, E]
            (the episode had not ended before the step). The loop then runs all ``max_steps``.

    Returns:
        name -> [E] metrics at each episode's end, ``done`` [E] bool (False: cut at max_steps),
        ``timeout`` [E] float32 (truncated without termination; the environment's own where it has
        one), and ``steps`` with ``trace``.
    """
    state = jax.vmap(env.init, in_axes=(0, None))(keys.reset, params)
    obs = jax.vmap(env.observe, in_axes=(0, None))(state, params)
    n = keys.reset.shape[0]
    final = jax.tree.map(jnp.zeros_like, jax.vmap(env.metrics)(state))
    carry0 = (state, obs, jnp.zeros(n, bool), jnp.zeros(n, bool), final, jnp.int32(0), keys.carry)

    def step(carry):
        state, obs, done, timed_out, final, t, key_carry = carry
        act_key, env_keys, key_carry = keys.at(t, key_carry)
        action = act(act_key, state, obs)
        action = jnp.where(done, action % env.n_control, action)  # finished: no more requests
        tr = env.batch_transition(env_keys, state, action, params)
        metrics = jax.vmap(env.metrics)(tr.state)
        ended = (tr.terminated | tr.truncated) & ~done
        final = jax.tree.map(lambda m, f: jnp.where(ended, m, f), metrics, final)
        timed_out = timed_out | (ended & tr.truncated & ~tr.terminated)
        record = None if trace is None else {"active": ~done, **trace(act_key, state, obs, action, tr)}
        obs = jax.vmap(env.observe, in_axes=(0, None))(tr.state, params)
        return (tr.state, obs, done | ended, timed_out, final, t + 1, key_carry), record

    if trace is None:
        cond = lambda c: (c[5] < max_steps) & ~jnp.all(c[2])  # noqa: E731
        out = jax.lax.while_loop(cond, lambda c: step(c)[0], carry0)
        steps = None
    else:
        out, steps = jax.lax.scan(lambda c, _: step(c), carry0, None, length=max_steps)
    _, _, done, timed_out, final, _, _ = out
    result = {**final, "done": done}
    result.setdefault("timeout", timed_out.astype(jnp.float32))
    return result if steps is None else {**result, "steps": steps}


def run_first_episodes(env: Any, act: Callable[[jax.Array, Any, Any], jax.Array], key: jax.Array, env_params: Any,
                       num_episodes: int, max_steps: int) -> dict[str, jax.Array]:
    """``run_episodes`` with one key stream (``stream_keys(key, num_episodes)``)."""
    return run_episodes(env, act, env_params, stream_keys(key, num_episodes), max_steps)


def episode_limit(env_params: Any, max_steps: int | None = None) -> int:
    """Most steps an episode can take: ``max_steps``, else the environment's ``horizon`` plus one
    step of slack, else 1000."""
    if max_steps is not None:
        return int(max_steps)
    horizon = getattr(env_params.env, "horizon", None)
    if horizon is None:
        return 1000
    return int(horizon) + 1


#: The name of an episode metric's mean over episodes, the same in training records, evaluation
#: files and tables (``summary_name``): rates for the 0/1 outcomes, ``mean_`` for the rest.
SUMMARY_NAMES = {
    "success": "success_rate",
    "collision": "collision_rate",
    "timeout": "timeout_rate",
    "length": "mean_length",
    "return": "mean_return",
    "plans_requested": "plans_per_episode",
    "plans_delivered": "plans_delivered_per_episode",
    "plans_discarded": "plans_discarded_per_episode",
    "done": "finished",
}


def plans_in_flight(per_episode: dict[str, Any]) -> np.ndarray:
    """[E] int: requests neither delivered nor discarded when each episode ended (0 or 1: for
    Freeze, > 0 means it ended standing still while waiting), from the per-episode counters."""
    return (np.asarray(per_episode["plans_requested"], np.int64) - np.asarray(per_episode["plans_delivered"], np.int64)
            - np.asarray(per_episode["plans_discarded"], np.int64))


def summary_name(metric: str) -> str:
    """``success`` -> ``success_rate``, ``plans_requested`` -> ``plans_per_episode``, other ``m`` -> ``mean_m``."""
    return SUMMARY_NAMES.get(metric, f"mean_{metric}")


def record_episode(env: Any, params: Any, act: Callable[[jax.Array, Any, Any], jax.Array], key: jax.Array,
                   steps: int) -> list[tuple[Any, Any]]:
    """Step one unbatched episode on the host (at most ``steps`` steps, stopping when it ends), for
    drawing it (``rtmr.viz.viewer`` draws the states, it never steps them).

    Args:
        act: ``act(key, state, observation) -> joint action`` for one environment.

    Returns:
        [(state, observation)] on the host, from the reset through the final step.
    """
    step = jax.jit(env.step)
    act = jax.jit(act)
    key_reset, key = jax.random.split(key)
    ts = jax.jit(env.reset)(key_reset, params)
    out = [jax.device_get((ts.state, ts.observation))]
    for _ in range(steps):
        key, key_act, key_step = jax.random.split(key, 3)
        action = act(key_act, ts.state, ts.observation)
        ts = step(key_step, ts.state, action, params)
        out.append(jax.device_get((ts.state, ts.observation)))
        if bool(ts.done):
            break
    return out


def in_chunks(total: int, size: int, run: Callable[[int, int], dict[str, Any]], axis: int = 0,
              progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """``total`` items in chunks of ``size`` (a compiled function's fixed batch), on the host:
    ``run(start, keep)`` computes the chunk from item ``start`` and returns arrays holding what
    counts of it (its first ``keep`` items; the last chunk is padded); they are joined along
    ``axis``. ``progress(done, total)`` after each chunk."""
    parts = []
    for start in range(0, total, size):
        keep = min(size, total - start)
        parts.append({k: np.asarray(v) for k, v in jax.device_get(run(start, keep)).items()})
        if progress is not None:
            progress(start + keep, total)
    return {k: np.concatenate([p[k] for p in parts], axis=axis) for k in parts[0]}
