"""The torso's two convolutions in other layouts, against the network's own (patches + dense); prints JSON.

The second convolution (3 x 3, stride 2 on the first's 8 x 8 x 16 output) is nine strided slices
and a concatenation in ``rtmr.train.networks``. Here it is also written as space-to-depth plus a
2 x 2 stride-1 convolution with the kernel zero-padded to 4 x 4 (four slices instead of nine), the
same function of the same parameters:

* ``s2d_patches``: the first layer's patches ordered so its output already is space-to-depth;
* ``s2d_explicit``: the first layer as today, then an explicit space-to-depth;
* ``shifted_sums``: one matmul into the four shifted partial products, then their sum.

For each: the largest difference from today's forward pass and gradient, and the best
wall time (best of ``--repeats``) of the forward pass and of a gradient on ``--batch`` samples (Table 3's minibatch is
8,192). Measured in ``docs/performance.md`` (all slower than today's).

    python bench/conv_layouts.py              # Table 3's minibatch
    python bench/conv_layouts.py --batch 64 --repeats 1   # seconds (the test)
"""

from __future__ import annotations

import argparse
import json

import jax
import jax.numpy as jnp
from profile_training import timed  # this folder's (a script's own folder is on sys.path)

from rtmr.train.networks import extract_patches


def _conv2_kernel(k2: jax.Array) -> jax.Array:
    """[144, 32] (ky, kx, c) kernel -> [4, 4, 16, 32] zero-padded, as [a, sy, b, sx, c, f] blocks."""
    return jnp.pad(k2.reshape(3, 3, 16, 32), ((0, 1), (0, 1), (0, 0), (0, 0))).reshape(2, 2, 2, 2, 16, 32)


def _head(x: jax.Array, kd: jax.Array) -> jax.Array:
    return jax.nn.relu(x.reshape(x.shape[0], -1) @ kd)


def today(p, image):
    k1, b1, k2, b2, kd = p
    x = image.astype(jnp.float32) / 255.0
    x = jax.nn.relu(extract_patches(x, 4, 4) @ k1 + b1)  # [B, 8, 8, 16]
    return _head(jax.nn.relu(extract_patches(x, 3, 2) @ k2 + b2), kd)  # [B, 4, 4, 32] -> [B, 128]


def _four_slices(s, k2, b2, kd):
    """s [B, 4, 4, 64] space-to-depth of the first layer's output -> the head's output."""
    s = jnp.pad(s, ((0, 0), (0, 1), (0, 1), (0, 0)))  # [B, 5, 5, 64]
    k = _conv2_kernel(k2).transpose(0, 2, 1, 3, 4, 5).reshape(4 * 64, 32)  # [(a, b, sy, sx, c), f]
    cols = jnp.concatenate([s[:, a:a + 4, b:b + 4] for a in (0, 1) for b in (0, 1)], axis=-1)
    return _head(jax.nn.relu(cols @ k + b2), kd)


def s2d_patches(p, image):
    k1, b1, k2, b2, kd = p
    n = image.shape[0]
    x = image.astype(jnp.float32) / 255.0
    x = x.reshape(n, 4, 2, 4, 4, 2, 4, 5).transpose(0, 1, 4, 2, 5, 3, 6, 7).reshape(n, 4, 4, 2, 2, 80)
    return _four_slices(jax.nn.relu(x @ k1 + b1).reshape(n, 4, 4, 64), k2, b2, kd)


def _s2d(z):
    n = z.shape[0]
    return z.reshape(n, 4, 2, 4, 2, 16).transpose(0, 1, 3, 2, 4, 5).reshape(n, 4, 4, 64)


def s2d_explicit(p, image):
    k1, b1, k2, b2, kd = p
    x = image.astype(jnp.float32) / 255.0
    return _four_slices(_s2d(jax.nn.relu(extract_patches(x, 4, 4) @ k1 + b1)), k2, b2, kd)


def shifted_sums(p, image):
    k1, b1, k2, b2, kd = p
    n = image.shape[0]
    x = image.astype(jnp.float32) / 255.0
    s = jnp.pad(_s2d(jax.nn.relu(extract_patches(x, 4, 4) @ k1 + b1)), ((0, 0), (0, 1), (0, 1), (0, 0)))
    k = _conv2_kernel(k2).transpose(1, 3, 4, 0, 2, 5).reshape(64, 4 * 32)  # [(sy, sx, c), (a, b, f)]
    t = (s @ k).reshape(n, 5, 5, 2, 2, 32)
    out = sum(t[:, a:a + 4, b:b + 4, a, b] for a in (0, 1) for b in (0, 1))
    return _head(jax.nn.relu(out + b2), kd)


VARIANTS = {"today": today, "s2d_patches": s2d_patches, "s2d_explicit": s2d_explicit, "shifted_sums": shifted_sums}


def _loss(f):
    return lambda p, x: jnp.sum(f(p, x) ** 2) * 1e-3


def _times(fn, args, repeats: int) -> dict:
    """Best wall milliseconds of the jitted ``fn(*args)`` and XLA's FLOP count (``profile_training.timed``)."""
    t = timed(fn, *args, repeats=repeats)
    return {"best_ms": t["seconds"] * 1e3, "gflop_per_s": t["gflop_per_s"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=int, default=8192)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds over the variants")
    args = parser.parse_args()
    keys = jax.random.split(jax.random.PRNGKey(0), 5)
    image = jax.random.randint(keys[0], (args.batch, 32, 32, 5), 0, 256).astype(jnp.uint8)
    params = (jax.random.normal(keys[1], (80, 16)) * 0.1, jnp.full(16, 0.01),
              jax.random.normal(keys[2], (144, 32)) * 0.1, jnp.full(32, 0.01),
              jax.random.normal(keys[3], (512, 128)) * 0.05)
    ref_out = jax.jit(today)(params, image)
    ref_grad = jax.jit(jax.grad(_loss(today)))(params, image)
    result = {"batch": args.batch, "device": jax.devices()[0].device_kind, "variants": {}}
    for name, f in VARIANTS.items():
        grad = jax.jit(jax.grad(_loss(f)))(params, image)
        result["variants"][name] = {
            "forward_max_abs_diff": float(jnp.max(jnp.abs(jax.jit(f)(params, image) - ref_out))),
            "grad_max_rel_diff": max(float(jnp.max(jnp.abs(u - v)) / (jnp.max(jnp.abs(u)) + 1e-12))
                                     for u, v in zip(ref_grad, grad)),
            "rounds": [],
        }
    for _ in range(args.rounds):
        for name, f in VARIANTS.items():
            result["variants"][name]["rounds"].append({
                "forward": _times(f, (params, image), args.repeats),
                "gradient": _times(jax.grad(_loss(f)), (params, image), args.repeats),
            })
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
