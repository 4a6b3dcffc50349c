"""The policy's categorical distribution over joint actions, and the part of it a method leaves learned.

The policy is one categorical over the ``2 * n_control`` joint actions ``a = a^c + n_control a^p``
(10 for the gridworlds), so moving and requesting can be correlated. A method (``rtmr.train.methods``)
may override the control or the plan bit with a function of the state. The policy then only chooses
the remaining part, and what it chooses with is that part's *marginal*: for freeze while waiting,
``P(a^p) = Σ_c π(c, a^p)``; for fixed-N, ``P(a^c) = Σ_p π(a^c, p)``. Sampling a joint action and
overriding part of it draws exactly from that marginal, so PPO's importance ratio is the ratio of
marginals, and ``learned_log_prob`` is what the rollout records and the loss recomputes.

Using the log-probability of the executed (overridden) joint action instead would be wrong: it
would credit the advantage to a component the policy did not choose and push probability mass
around inside it, with no effect on behaviour but a biased gradient for the part that matters.

The deterministic action (``mode``) is the mode of the same marginal: the most likely learned part;
components that are overridden take the first index and are then replaced by the method.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def learned_log_prob(
    logits: jax.Array,
    action: jax.Array,
    control_learned: jax.Array | bool = True,
    plan_learned: jax.Array | bool = True,
) -> jax.Array:
    """log P(the learned components of ``action``) under the joint categorical.

    Args:
        logits: [..., A] unnormalised joint log-probabilities, A = 2 * n_control.
        action: [...] int32 joint action (executed; overridden components are ignored).
        control_learned: [...] bool, the control was chosen by the policy.
        plan_learned: [...] bool, the plan bit was chosen by the policy.

    Returns:
        [...] float32; 0 where nothing was learned.
    """
    n_actions = logits.shape[-1]
    n_control = n_actions // 2
    ids = jnp.arange(n_actions)
    action = jnp.asarray(action)[..., None]
    control_learned = jnp.asarray(control_learned)[..., None]
    plan_learned = jnp.asarray(plan_learned)[..., None]
    same_control = ~control_learned | (ids % n_control == action % n_control)
    same_plan = ~plan_learned | (ids // n_control == action // n_control)
    consistent = same_control & same_plan  # [..., A]: joint actions that agree on the learned parts
    log_z = jax.nn.logsumexp(logits, axis=-1)
    return jax.nn.logsumexp(jnp.where(consistent, logits, -jnp.inf), axis=-1) - log_z


def entropy(logits: jax.Array) -> jax.Array:
    """[...] entropy of the joint categorical (nats)."""
    log_p = jax.nn.log_softmax(logits, axis=-1)
    return -jnp.sum(jnp.exp(log_p) * log_p, axis=-1)


def mode(
    logits: jax.Array,
    control_learned: jax.Array | bool = True,
    plan_learned: jax.Array | bool = True,
) -> jax.Array:
    """[...] int32 most likely joint action as far as the learned components go."""
    n_actions = logits.shape[-1]
    lead = logits.shape[:-1]
    candidates = jnp.broadcast_to(jnp.arange(n_actions), (*lead, n_actions))
    cl = jnp.broadcast_to(jnp.asarray(control_learned), lead)[..., None]
    pl = jnp.broadcast_to(jnp.asarray(plan_learned), lead)[..., None]
    scores = learned_log_prob(logits[..., None, :], candidates, cl, pl)  # [..., A]
    return jnp.argmax(scores, axis=-1).astype(jnp.int32)


def sample(key: jax.Array, logits: jax.Array) -> jax.Array:
    """[...] int32 joint action drawn from the categorical. ``key`` is one key, or one per row."""
    lead = logits.shape[:-1]
    key_shape = _key_batch_shape(key)
    if key_shape == ():
        return jax.random.categorical(key, logits, axis=-1).astype(jnp.int32)
    if key_shape != lead:
        raise ValueError(f"keys of batch shape {key_shape} do not match logits of batch shape {lead}")
    flat_keys = key.reshape((-1, *key.shape[len(lead):]))
    flat = jax.vmap(lambda k, l: jax.random.categorical(k, l))(flat_keys, logits.reshape(-1, logits.shape[-1]))
    return flat.reshape(lead).astype(jnp.int32)


def _key_batch_shape(key: jax.Array) -> tuple[int, ...]:
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return tuple(key.shape)
    return tuple(key.shape[:-1])  # raw uint32 keys: [..., 2]
