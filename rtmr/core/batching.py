"""Run an expensive per-environment function only where a batch needs it.

Under ``jax.vmap`` a ``lax.cond`` with a batched predicate runs both branches for every element,
so computing a plan "only on delivery" inside a vmapped step still computes one for every
environment on every step. ``map_where`` works at the batch level instead: it compacts the
indices that need the function (``jnp.nonzero(..., size=chunk)``), gathers their inputs, runs the
vmapped function on that chunk, and scatters the results back, in a loop that takes as many
chunks as there are flagged elements. Its cost scales with the number of flagged elements, not
with the batch size; with nothing flagged it costs one ``any`` over the mask.

The real-time wrapper uses it to deliver plans; the vectorised runner uses it to reset finished
episodes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp


def map_where(
    fn: Callable[[Any], Any],
    mask: jax.Array,
    inputs: Any,
    outputs: Any,
    chunk: int,
) -> Any:
    """``outputs`` with ``outputs[i] = fn(inputs[i])`` wherever ``mask[i]``.

    Args:
        fn: a function of one (unbatched) input pytree, returning one output pytree whose
            structure and shapes match one element of ``outputs``.
        mask: [B] bool, where to compute.
        inputs: pytree with leading dimension B.
        outputs: pytree with leading dimension B, kept where ``mask`` is False.
        chunk: static number of elements computed together per loop iteration (>= 1).

    Returns:
        pytree like ``outputs``.
    """
    batched_fn = jax.vmap(fn)
    return map_where_chunks(lambda taken, valid: batched_fn(taken), mask, inputs, outputs, chunk)


def map_where_chunks(
    fn: Callable[[Any, jax.Array], Any],
    mask: jax.Array,
    inputs: Any,
    outputs: Any,
    chunk: int,
) -> Any:
    """``map_where`` with ``fn`` given a whole chunk at once: ``fn(inputs [c], valid [c] bool)``
    returns outputs [c], ``c = min(chunk, B)``; ``valid`` is False on the padding of a chunk that is
    not full (its inputs are a clipped copy; its outputs are dropped). For a function that must see
    the chunk as one batch, e.g. one host callback a chunk (``rtmr.core.planner.HostPlanner``)."""
    if chunk < 1:
        raise ValueError(f"chunk={chunk} is not allowed: chunk must be an integer >= 1")
    batch = mask.shape[0]
    chunk = min(chunk, batch)

    def body(carry):
        remaining, out = carry
        (idx,) = jnp.nonzero(remaining, size=chunk, fill_value=batch)
        # Padding indices (== batch) are clipped for the gather and dropped by the scatter.
        taken = jax.tree.map(lambda x: jnp.take(x, idx, axis=0, mode="clip"), inputs)
        result = fn(taken, idx < batch)
        out = jax.tree.map(lambda o, r: o.at[idx].set(r.astype(o.dtype), mode="drop"), out, result)
        remaining = remaining.at[idx].set(False, mode="drop")
        return remaining, out

    _, outputs = jax.lax.while_loop(lambda c: jnp.any(c[0]), body, (mask, outputs))
    return outputs
