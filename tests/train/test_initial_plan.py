"""``NetworkConfig.initial_plan_probability``: the untrained policy's request probability, and a
setting added after runs were saved, so the configs that do not use it keep their hashes."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rtmr.core.realtime import RealTimeObservation
from rtmr.core.validation import ConfigError
from rtmr.train.config import NetworkConfig, TrainConfig, config_hash, from_json, to_json
from rtmr.train.networks import make_network
from rtmr.train.presets import beyond_preset, preset


def _request_and_control_marginals(config: NetworkConfig, n_control: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """P(request) [B] and P(control) [B, n_control] of an untrained network on random images."""
    network = make_network(2 * n_control, config)
    b = 64
    image = jax.random.randint(jax.random.key(1), (b, 16, 16, 5), 0, 256).astype(jnp.uint8)
    observation = RealTimeObservation(base=image, wait_fraction=jax.random.uniform(jax.random.key(2), (b,)),
                                      waiting=jnp.arange(b) % 2 == 0)
    params = network.init(jax.random.key(0), observation)
    logits, _ = network.apply(params, observation)
    p = np.asarray(jax.nn.softmax(logits, axis=-1))
    return p[:, n_control:].sum(-1), p[:, :n_control] + p[:, n_control:]


@pytest.mark.parametrize("probability", [0.05, 0.3, 0.9])
def test_the_untrained_policy_requests_with_the_set_probability(probability):
    request, control = _request_and_control_marginals(NetworkConfig(initial_plan_probability=probability))
    np.testing.assert_allclose(request, probability, atol=0.01)
    np.testing.assert_allclose(control, 0.2, atol=0.01)  # the control stays near-uniform


def test_the_plain_initialisation_requests_about_half_the_time():
    request, _ = _request_and_control_marginals(NetworkConfig())
    np.testing.assert_allclose(request, 0.5, atol=0.01)
    params = make_network(10, NetworkConfig()).init(
        jax.random.key(0), RealTimeObservation(base=jnp.zeros((1, 8, 8, 5), jnp.uint8),
                                               wait_fraction=jnp.zeros(1), waiting=jnp.zeros(1, bool)))
    assert not np.asarray(params["params"]["policy"]["bias"]).any()  # flax's zeros, as before the setting


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_a_probability_outside_the_open_unit_interval_is_refused(bad):
    with pytest.raises(ConfigError, match="initial_plan_probability"):
        NetworkConfig(initial_plan_probability=bad)


def test_a_config_without_the_setting_keeps_the_json_and_hash_it_had_before_it_existed():
    config = preset("quick", env="Glide-v1", method="freeze")
    saved = to_json(config)
    assert set(saved["network"]) == {"conv", "hidden", "shared"}  # as every run folder saved so far
    assert from_json(saved) == config and config_hash(from_json(saved)) == config_hash(config)
    assert beyond_preset(config) == {}

    changed = dataclasses.replace(config, network=dataclasses.replace(config.network, initial_plan_probability=0.05))
    assert to_json(changed)["network"]["initial_plan_probability"] == 0.05
    assert from_json(to_json(changed)) == changed and config_hash(changed) != config_hash(config)
    assert beyond_preset(changed) == {"network.initial_plan_probability": 0.05}  # the results row's `training`


def test_the_command_line_takes_the_setting():
    from rtmr.train.commands import parse

    config, _ = parse(["--preset", "smoke", "--env", "Glide-v1", "--initial-plan-probability", "0.05"]).resolved()
    assert isinstance(config, TrainConfig) and config.network.initial_plan_probability == 0.05
    assert parse(["--preset", "smoke"]).resolved()[0].network.initial_plan_probability is None
