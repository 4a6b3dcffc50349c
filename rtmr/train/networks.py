"""The actor-critic network: a small CNN over the image plus the vector and the two wait scalars.

Input: ``RealTimeObservation`` with ``base`` the environment's observation in any form of
``rtmr.core.interface.ObservationSpec`` (an image [..., H, W, C], a vector [..., *D], or
``ImageAndVector`` with both), ``wait_fraction`` [...] and ``waiting`` [...]. A uint8 image is
scaled to [0, 1] inside the network; a vector is flattened and joined, with the wait scalars, after
the image features (a vector-only observation skips the convolutions). Output: joint-action logits
[..., A] and a value [...].

Convolutions are written as patch extraction followed by a dense layer (``patch_conv``): the same
maths as a VALID convolution, but on XLA:CPU ``flax.linen.Conv``'s gradient inside ``lax.scan``
ran ~60× slower than strided slices (``docs/training.md`` has the measurements). A layer whose kernel
equals its stride is a reshape (non-overlapping patches); otherwise the patches are strided slices.
Inputs smaller than a whole number of strides are zero-padded at the bottom/right edge, so any
[H, W] works (the 9 × 9 toy maze as well as the 32 × 32 gridworld views).

Initialisation follows PureJaxRL: orthogonal, gain √2 in the torso, 0.01 for the policy head (a
near-uniform initial policy) and 1 for the value head. ``plan_bias`` (``NetworkConfig.
initial_plan_probability``) starts the policy head's bias at ``plan_bias`` for the joint actions that
request a plan (``a >= n_control``) and 0 for the rest, so the untrained policy requests with
probability ``sigmoid(plan_bias)`` and still chooses its control near-uniformly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

from rtmr.core.interface import observation_parts


def _pad_to(x: jax.Array, kernel: int, stride: int) -> tuple[jax.Array, int, int]:
    """Zero-pad [B, H, W, C] at the far edges so (H - kernel) and (W - kernel) are whole strides."""
    h, w = x.shape[1], x.shape[2]
    out_h = max(-(-(h - kernel) // stride), 0) + 1
    out_w = max(-(-(w - kernel) // stride), 0) + 1
    pad_h = (out_h - 1) * stride + kernel - h
    pad_w = (out_w - 1) * stride + kernel - w
    if pad_h or pad_w:
        x = jnp.pad(x, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)))
    return x, out_h, out_w


def extract_patches(x: jax.Array, kernel: int, stride: int) -> jax.Array:
    """[B, H, W, C] -> [B, H', W', kernel * kernel * C] patches (VALID after edge padding)."""
    x, out_h, out_w = _pad_to(x, kernel, stride)
    b, _, _, c = x.shape
    if kernel == stride:
        x = x[:, : out_h * kernel, : out_w * kernel]
        x = x.reshape(b, out_h, kernel, out_w, kernel, c).transpose(0, 1, 3, 2, 4, 5)
        return x.reshape(b, out_h, out_w, kernel * kernel * c)
    cols = [
        x[:, dy : dy + stride * (out_h - 1) + 1 : stride, dx : dx + stride * (out_w - 1) + 1 : stride, :]
        for dy in range(kernel)
        for dx in range(kernel)
    ]
    return jnp.concatenate(cols, axis=-1)


class PatchConv(nn.Module):
    """A VALID convolution as patches + dense (see the module docstring)."""

    features: int
    kernel: int
    stride: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        patches = extract_patches(x, self.kernel, self.stride)
        return nn.Dense(self.features, kernel_init=nn.initializers.orthogonal(math.sqrt(2)))(patches)


class Torso(nn.Module):
    """Image (or None) and scalars -> a [B, hidden] feature vector."""

    conv: Sequence[tuple[int, int, int]]
    hidden: int

    @nn.compact
    def __call__(self, image: jax.Array | None, scalars: jax.Array) -> jax.Array:
        parts = []
        if image is not None:  # [B, H, W, C] float32, already scaled
            x = image
            for features, kernel, stride in self.conv:
                x = nn.relu(PatchConv(features, kernel, stride)(x))
            parts.append(x.reshape(x.shape[0], -1))
        x = jnp.concatenate([*parts, scalars], axis=-1)
        return nn.relu(nn.Dense(self.hidden, kernel_init=nn.initializers.orthogonal(math.sqrt(2)))(x))


class ActorCritic(nn.Module):
    """Joint-action logits and a value from a ``RealTimeObservation`` (any leading batch shape)."""

    num_actions: int
    conv: Sequence[tuple[int, int, int]] = ((16, 4, 4), (32, 3, 2))
    hidden: int = 128
    shared: bool = True
    plan_bias: float = 0.0
    """Initial bias of the requesting joint actions' logits (0: the plain initialisation)."""

    @nn.compact
    def __call__(self, observation: Any) -> tuple[jax.Array, jax.Array]:
        lead = jnp.shape(observation.waiting)
        image, vector = observation_parts(observation.base, lead)
        wait = jnp.stack(
            [
                jnp.asarray(observation.wait_fraction, jnp.float32).reshape(-1),
                jnp.asarray(observation.waiting, jnp.float32).reshape(-1),
            ],
            axis=-1,
        )
        scalars = wait if vector is None else jnp.concatenate([vector, wait], axis=-1)
        features = Torso(self.conv, self.hidden, name="torso")(image, scalars)
        value_features = features if self.shared else Torso(self.conv, self.hidden, name="value_torso")(image, scalars)
        logits = nn.Dense(self.num_actions, kernel_init=nn.initializers.orthogonal(0.01),
                          bias_init=plan_bias_init(self.plan_bias), name="policy")(features)
        value = nn.Dense(1, kernel_init=nn.initializers.orthogonal(1.0), name="value")(value_features)
        return logits.reshape((*lead, self.num_actions)), value.reshape(lead)


def plan_bias_init(plan_bias: float):
    """The policy head's bias initialiser: ``plan_bias`` on the second half of the joint actions
    (those with the plan bit set), 0 on the first; all zeros (flax's default) when it is 0."""
    if plan_bias == 0.0:
        return nn.initializers.zeros

    def init(key: jax.Array, shape: tuple[int, ...], dtype: Any = jnp.float32) -> jax.Array:
        del key
        (n_actions,) = shape
        return jnp.where(jnp.arange(n_actions) >= n_actions // 2, plan_bias, 0.0).astype(dtype)

    return init


def make_network(num_actions: int, config: Any) -> ActorCritic:
    """The network for a ``NetworkConfig``."""
    p = config.initial_plan_probability
    return ActorCritic(
        num_actions=num_actions,
        conv=tuple(tuple(layer) for layer in config.conv),
        hidden=config.hidden,
        shared=config.shared,
        plan_bias=0.0 if p is None else math.log(p / (1.0 - p)),
    )


def count_params(params: Any) -> int:
    return int(sum(x.size for x in jax.tree.leaves(params)))
