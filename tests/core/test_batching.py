import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtmr.core.batching import map_where


@settings(max_examples=25, deadline=None)
@given(mask=st.lists(st.booleans(), min_size=1, max_size=20), chunk=st.integers(1, 7))
def test_map_where_equals_computing_everywhere_and_selecting(mask, chunk):
    mask = jnp.asarray(mask)
    b = mask.shape[0]
    inputs = {"a": jnp.arange(b, dtype=jnp.float32), "b": jnp.arange(2 * b).reshape(b, 2)}
    outputs = {"y": -jnp.ones((b,)), "z": -jnp.ones((b, 2), jnp.int32)}

    def fn(x):
        return {"y": x["a"] ** 2 + 1, "z": x["b"] * 3}

    got = map_where(fn, mask, inputs, outputs, chunk)
    every = jax.vmap(fn)(inputs)
    want = jax.tree.map(lambda e, o: jnp.where(mask.reshape((-1,) + (1,) * (e.ndim - 1)), e, o), every, outputs)
    np.testing.assert_array_equal(got["y"], want["y"])
    np.testing.assert_array_equal(got["z"], want["z"])


def test_map_where_calls_the_function_only_on_flagged_elements():
    calls = []

    def fn(x):
        jax.debug.callback(lambda v: calls.append(np.asarray(v).copy()), x)
        return x + 1

    mask = jnp.zeros(64, bool).at[jnp.array([3, 40])].set(True)
    out = map_where(fn, mask, jnp.arange(64), jnp.zeros(64, jnp.int32), chunk=4)
    jax.block_until_ready(out)
    assert out[3] == 4 and out[40] == 41 and int(jnp.sum(out != 0)) == 2
    # one chunk of 4 computed: the two flagged elements plus two clipped padding slots
    assert len(calls) == 4
    none = map_where(fn, jnp.zeros(64, bool), jnp.arange(64), jnp.zeros(64, jnp.int32), chunk=4)
    jax.block_until_ready(none)
    assert len(calls) == 4  # nothing flagged: not called at all


def test_bad_chunk():
    with pytest.raises(ValueError, match="chunk"):
        map_where(lambda x: x, jnp.ones(2, bool), jnp.zeros(2), jnp.zeros(2), 0)
