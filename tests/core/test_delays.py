import jax
import numpy as np
import pytest

from rtmr.core import delays
from rtmr.core.validation import ConfigError


def test_fixed_always_draws_its_value():
    d = delays.fixed(7)
    draws = jax.vmap(d.sample)(jax.random.split(jax.random.key(0), 100))
    assert set(np.asarray(draws).tolist()) == {7}
    assert d.max == 7 and d.describe() == "fixed(7)"


def test_uniform_and_categorical_frequencies():
    keys = jax.random.split(jax.random.key(1), 20000)
    u = np.asarray(jax.vmap(delays.uniform(3, 6).sample)(keys))
    assert set(u.tolist()) == {3, 4, 5, 6}
    np.testing.assert_allclose(np.bincount(u)[3:] / u.size, 0.25, atol=0.02)
    c = np.asarray(jax.vmap(delays.categorical([2, 20], [3, 1]).sample)(keys))
    assert abs(np.mean(c == 2) - 0.75) < 0.02


def test_fixed_delays_share_one_shape():
    a, b = delays.fixed(2), delays.fixed(20)
    assert jax.tree.map(np.shape, a) == jax.tree.map(np.shape, b)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "3"])
def test_bad_fixed_delay(bad):
    with pytest.raises(ConfigError, match="delay"):
        delays.fixed(bad)


def test_bad_distributions():
    with pytest.raises(ConfigError, match="at least one value"):
        delays.categorical([], [])
    with pytest.raises(ConfigError, match="delay values"):
        delays.categorical([0, 2], [1, 1])
    with pytest.raises(ConfigError, match="delay probs"):
        delays.categorical([1, 2], [-1, 2])
    with pytest.raises(ConfigError, match="delay probs"):
        delays.categorical([1, 2], [0, 0])
