"""GAE, the PPO loss and the learned-part log-probabilities against hand-computed values."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rtmr.train import distribution
from rtmr.train.config import PPOConfig
from rtmr.train.ppo import Batch, compute_gae, ppo_loss

R = np.array([1.0, 2.0, 3.0])
V = np.array([10.0, 20.0, 30.0])
BOOT = 40.0
GAMMA, LAMBDA = 0.5, 0.5


def _gae(truncation, termination):
    col = lambda x: jnp.asarray(np.asarray(x, np.float32)[:, None])  # noqa: E731  [T, 1]
    vs, adv = compute_gae(col(truncation), col(termination), col(R), col(V), jnp.array([BOOT], jnp.float32),
                          LAMBDA, GAMMA)
    return np.asarray(vs)[:, 0], np.asarray(adv)[:, 0]


def test_gae_without_episode_ends():
    # δ = r + γ v' - v = [1, -3, -7]; A = δ + γλ A' = [-0.1875, -4.75, -7]; vs = v + A.
    vs, adv = _gae([0, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(vs, [9.8125, 15.25, 23.0])
    # Brax's advantage is r + γ vs' - v (bootstrap 40 after the last step).
    np.testing.assert_allclose(adv, [1 + 0.5 * 15.25 - 10, 2 + 0.5 * 23 - 20, 3 + 0.5 * 40 - 30])


def test_gae_termination_bootstraps_from_zero():
    # Step 1 terminates: δ1 = 2 - 20 = -18 and nothing flows back across it.
    vs, adv = _gae([0, 0, 0], [0, 1, 0])
    np.testing.assert_allclose(vs, [10 + 1 + 0.25 * -18, 20 - 18, 23.0])
    np.testing.assert_allclose(adv, [1 + 0.5 * 2.0 - 10, 2 - 20, -7.0])


def test_gae_truncation_is_masked_out():
    # Step 1 times out: its TD error and advantage are zeroed, its target is its own value, and
    # step 0 bootstraps from v1 = V(last observation of the timed-out episode) = 20.
    vs, adv = _gae([0, 1, 0], [0, 0, 0])
    np.testing.assert_allclose(vs, [11.0, 20.0, 23.0])
    np.testing.assert_allclose(adv, [1.0, 0.0, -7.0])


def test_reward_on_the_time_out_step_reaches_no_target():
    # Whatever the time-out step pays (a refund there, say), no value target or advantage moves;
    # the same change one step earlier moves both (docs/results/worlds/README.md relies on this).
    col = lambda x: jnp.asarray(np.asarray(x, np.float32)[:, None])  # noqa: E731  [T, 1]

    def gae(rewards):
        vs, adv = compute_gae(col([0, 1, 0]), col([0, 0, 0]), col(rewards), col(V), jnp.array([BOOT], jnp.float32),
                              LAMBDA, GAMMA)
        return np.asarray(vs), np.asarray(adv)

    base = gae(R)
    refunded = gae(R - np.array([0.0, 5.0, 0.0]))
    earlier = gae(R - np.array([5.0, 0.0, 0.0]))
    for a, b in zip(base, refunded):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(base[0], earlier[0]) and not np.allclose(base[1], earlier[1])


def test_gae_has_no_gradient():
    f = lambda v: compute_gae(jnp.zeros((3, 1)), jnp.zeros((3, 1)), jnp.ones((3, 1)), v, jnp.zeros(1), 0.9, 0.9)[1].sum()  # noqa: E731
    assert np.all(np.asarray(jax.grad(f)(jnp.ones((3, 1)))) == 0)


def _softmax(x):
    e = np.exp(x - x.max(-1, keepdims=True))
    return e / e.sum(-1, keepdims=True)


def test_learned_log_prob_is_the_marginal_of_the_learned_part():
    logits = jnp.asarray(np.random.default_rng(0).normal(size=10), jnp.float32)
    p = _softmax(np.asarray(logits, np.float64))
    action = 7  # control 2, plan bit 1
    full = float(distribution.learned_log_prob(logits, action, True, True))
    plan_only = float(distribution.learned_log_prob(logits, action, False, True))
    control_only = float(distribution.learned_log_prob(logits, action, True, False))
    nothing = float(distribution.learned_log_prob(logits, action, False, False))
    np.testing.assert_allclose(full, np.log(p[7]), rtol=1e-5)
    np.testing.assert_allclose(plan_only, np.log(p[5:].sum()), rtol=1e-5)
    np.testing.assert_allclose(control_only, np.log(p[2] + p[7]), rtol=1e-5)
    assert nothing == pytest.approx(0.0, abs=1e-6)


def test_mode_takes_the_mode_of_the_learned_marginal():
    # Joint mode is (control 0, request): 0.4. But the plan-bit marginal prefers no request (0.6).
    p = np.array([0.12, 0.12, 0.12, 0.12, 0.12, 0.4, 0.0, 0.0, 0.0, 0.0]) + 1e-9
    logits = jnp.log(jnp.asarray(p / p.sum(), jnp.float32))
    assert int(distribution.mode(logits)) == 5
    assert int(distribution.mode(logits, False, True)) // 5 == 0
    batch = jnp.stack([logits, logits])
    np.testing.assert_array_equal(distribution.mode(batch, jnp.array([True, False]), True) // 5, [1, 0])


def _loss_by_hand(logits, values, boot, action, old_logp, reward, terminated, truncated, cfg):
    """Numpy re-derivation of Brax's loss for one sequence [T]."""
    t_len = len(reward)
    keep = 1 - truncated
    cont = 1 - terminated * (1 - truncated)
    v_next = np.append(values[1:], boot)
    delta = (reward + cfg.discounting * cont * v_next - values) * keep
    acc, gae = 0.0, np.zeros(t_len)
    for t in reversed(range(t_len)):
        acc = delta[t] + cfg.discounting * cont[t] * keep[t] * cfg.gae_lambda * acc
        gae[t] = acc
    vs = gae + values
    adv = (reward + cfg.discounting * cont * np.append(vs[1:], boot) - values) * keep
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    logp = np.log(_softmax(logits)[np.arange(t_len), action])
    ratio = np.exp(logp - old_logp)
    eps = cfg.clipping_epsilon
    policy = -np.mean(np.minimum(ratio * adv, np.clip(ratio, 1 - eps, 1 + eps) * adv))
    value = 0.5 * cfg.vf_loss_coefficient * np.mean((vs - values) ** 2)
    p = _softmax(logits)
    entropy = -np.mean(np.sum(p * np.log(p), -1))
    return policy, value, entropy


def test_ppo_loss_matches_a_hand_computation():
    rng = np.random.default_rng(1)
    t_len = 5
    logits = rng.normal(size=(t_len, 10))
    values = rng.normal(size=t_len)
    boot = 0.7
    action = rng.integers(0, 10, size=t_len)
    old_logp = np.log(_softmax(logits)[np.arange(t_len), action]) + rng.normal(scale=0.3, size=t_len)
    reward = rng.normal(size=t_len)
    terminated = np.array([0, 0, 1, 0, 0.0])
    truncated = np.array([0, 0, 0, 1, 0.0])
    cfg = PPOConfig(discounting=0.9, gae_lambda=0.8, clipping_epsilon=0.2, entropy_cost=0.01)

    # A stand-in network: observations are step indices, parameters are the outputs.
    params = {"logits": jnp.asarray(logits, jnp.float32), "values": jnp.asarray(np.append(values, boot), jnp.float32)}
    apply_fn = lambda prm, obs: (prm["logits"][jnp.minimum(obs, t_len - 1)], prm["values"][obs])  # noqa: E731
    batch = Batch(
        observation=jnp.arange(t_len)[None],
        action=jnp.asarray(action[None], jnp.int32),
        control_learned=jnp.ones((1, t_len), bool),
        plan_learned=jnp.ones((1, t_len), bool),
        log_prob=jnp.asarray(old_logp[None], jnp.float32),
        reward=jnp.asarray(reward[None], jnp.float32),
        terminated=jnp.asarray(terminated[None], bool),
        truncated=jnp.asarray(truncated[None], bool),
        bootstrap_observation=jnp.array([t_len]),
    )
    total, metrics = ppo_loss(params, apply_fn, batch, cfg)
    policy, value, entropy = _loss_by_hand(logits, values, boot, action, old_logp, reward, terminated, truncated, cfg)
    np.testing.assert_allclose(float(metrics["loss/policy"]), policy, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(metrics["loss/value"]), value, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(float(metrics["policy/entropy"]), entropy, rtol=1e-4)
    np.testing.assert_allclose(float(total), policy + value - 0.01 * entropy, rtol=1e-4, atol=1e-6)


def test_ppo_loss_counts_only_the_learned_part():
    # With the control overridden on every step, the control logits get no gradient.
    t_len = 4
    rng = np.random.default_rng(2)
    logits = jnp.asarray(rng.normal(size=(t_len, 10)), jnp.float32)
    action = jnp.array([[0, 6, 3, 9]], jnp.int32)
    params = {"logits": logits, "values": jnp.zeros(t_len + 1)}
    apply_fn = lambda prm, obs: (prm["logits"][jnp.minimum(obs, t_len - 1)], prm["values"][obs])  # noqa: E731
    batch = Batch(
        observation=jnp.arange(t_len)[None],
        action=action,
        control_learned=jnp.zeros((1, t_len), bool),
        plan_learned=jnp.ones((1, t_len), bool),
        log_prob=distribution.learned_log_prob(logits, action[0], False, True)[None] - 0.1,
        reward=jnp.asarray(rng.normal(size=(1, t_len)), jnp.float32),
        terminated=jnp.zeros((1, t_len), bool),
        truncated=jnp.zeros((1, t_len), bool),
        bootstrap_observation=jnp.array([t_len]),
    )
    grads = jax.grad(lambda prm: ppo_loss(prm, apply_fn, batch, PPOConfig())[1]["loss/policy"])(params)["logits"]
    g = np.asarray(grads).reshape(t_len, 2, 5)  # [T, plan bit, control]
    # Shifting logits within one plan bit (a change of the control given the bit) leaves the
    # marginal unchanged, so the gradient is the same for every control of a plan bit ... up to the
    # softmax weights: what must vanish is the gradient projected on "mass inside a bit".
    p = np.asarray(jax.nn.softmax(logits)).reshape(t_len, 2, 5)
    inner = g / np.maximum(p, 1e-12)  # d loss / d log-mass of each joint action
    np.testing.assert_allclose(inner - inner.mean(axis=2, keepdims=True), 0.0, atol=1e-4)
    assert np.abs(g).max() > 1e-4  # the plan bit does get a gradient


def _random_minibatch(rng, b, t_len, obs_shape):
    """A minibatch of ``b`` sequences of random observations and signals for the real network."""
    from rtmr.core.realtime import RealTimeObservation

    def obs(*lead):
        return RealTimeObservation(
            base=jnp.asarray(rng.integers(0, 256, size=(*lead, *obs_shape)), jnp.uint8),
            wait_fraction=jnp.asarray(rng.random(lead), jnp.float32),
            waiting=jnp.asarray(rng.random(lead) < 0.5),
        )

    return Batch(
        observation=obs(b, t_len),
        action=jnp.asarray(rng.integers(0, 10, size=(b, t_len)), jnp.int32),
        control_learned=jnp.asarray(rng.random((b, t_len)) < 0.8),
        plan_learned=jnp.asarray(rng.random((b, t_len)) < 0.8),
        log_prob=jnp.asarray(np.log(0.1) + rng.normal(scale=0.2, size=(b, t_len)), jnp.float32),
        reward=jnp.asarray(rng.normal(size=(b, t_len)), jnp.float32),
        terminated=jnp.asarray(rng.random((b, t_len)) < 0.05),
        truncated=jnp.asarray(rng.random((b, t_len)) < 0.05),
        bootstrap_observation=obs(b),
    )


@pytest.mark.parametrize("chunk", [1, 2, 4])
def test_chunked_gradient_equals_the_one_pass_gradient(chunk):
    from rtmr.train.config import NetworkConfig
    from rtmr.train.networks import make_network
    from rtmr.train.ppo import ppo_loss_and_grad

    rng = np.random.default_rng(3)
    batch = _random_minibatch(rng, b=8, t_len=6, obs_shape=(12, 12, 5))
    network = make_network(10, NetworkConfig(conv=((8, 4, 4), (8, 3, 1)), hidden=16))
    params = network.init(jax.random.PRNGKey(0), jax.tree.map(lambda x: x[0, 0], batch.observation))
    cfg = PPOConfig(entropy_cost=0.01)
    (total, metrics), grads = jax.value_and_grad(ppo_loss, has_aux=True)(params, network.apply, batch, cfg)
    (c_total, c_metrics), c_grads = ppo_loss_and_grad(params, network.apply, batch, cfg, chunk)
    np.testing.assert_allclose(float(c_total), float(total), rtol=1e-5, atol=1e-7)
    for name in metrics:
        np.testing.assert_allclose(float(c_metrics[name]), float(metrics[name]), rtol=1e-5, atol=1e-6, err_msg=name)
    for got, want in zip(jax.tree.leaves(c_grads), jax.tree.leaves(grads)):
        np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-4, atol=1e-6)
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grads)) > 1e-3  # a gradient to compare


def test_update_chunk_must_divide_the_minibatch():
    from rtmr.core.validation import ConfigError

    with pytest.raises(ConfigError, match="update_chunk"):
        PPOConfig(batch_size=256, update_chunk=24)
    with pytest.raises(ConfigError, match="update_chunk"):
        PPOConfig(update_chunk=0)
    assert PPOConfig(batch_size=256, update_chunk=16).update_chunk == 16
