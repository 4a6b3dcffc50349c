"""Drawing world-space shapes into a square image window (an egocentric crop).

A window is ``n × n`` pixels of ``units_per_pixel`` world units each, whose top-left corner is at
world position ``origin`` (x, y); pixel ``[row, col]`` covers
``x in [origin_x + col * u, origin_x + (col + 1) * u)`` and likewise for y with ``row``.
Values are coverage fractions in [0, 1] (float32) so that shapes not aligned to pixels still draw
with their true area; callers quantise to uint8 for storage.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def _pixel_edges(origin: jax.Array, units_per_pixel: float, n: int) -> tuple[jax.Array, jax.Array]:
    """[n] left/top edges along x and y."""
    steps = jnp.arange(n, dtype=jnp.float32) * units_per_pixel
    return origin[0] + steps, origin[1] + steps


def boxes(
    centers: jax.Array,
    half_sizes: jax.Array,
    mask: jax.Array,
    origin: jax.Array,
    units_per_pixel: float,
    n: int,
) -> jax.Array:
    """Axis-aligned boxes, drawn with their exact pixel coverage.

    Args:
        centers: [K, 2] float32 world (x, y).
        half_sizes: [K, 2] or [2] float32 half extents.
        mask: [K] bool, which boxes to draw.
        origin: [2] float32 world position of the window's top-left corner.
        units_per_pixel: world units per pixel (static).
        n: window size in pixels (static).

    Returns:
        [n, n] float32 coverage in [0, 1] (the maximum over boxes).
    """
    x0, y0 = _pixel_edges(origin.astype(jnp.float32), units_per_pixel, n)
    half = jnp.broadcast_to(jnp.asarray(half_sizes, jnp.float32), centers.shape)
    lo = centers.astype(jnp.float32) - half
    hi = centers.astype(jnp.float32) + half
    u = units_per_pixel
    cover_x = jnp.clip(jnp.minimum(x0[None, :] + u, hi[:, None, 0]) - jnp.maximum(x0[None, :], lo[:, None, 0]), 0, u) / u
    cover_y = jnp.clip(jnp.minimum(y0[None, :] + u, hi[:, None, 1]) - jnp.maximum(y0[None, :], lo[:, None, 1]), 0, u) / u
    cover = cover_y[:, :, None] * cover_x[:, None, :]  # [K, n(rows), n(cols)]
    return jnp.max(jnp.where(mask[:, None, None], cover, 0.0), axis=0, initial=0.0)


def disks(
    centers: jax.Array,
    radius: float | jax.Array,
    mask: jax.Array,
    origin: jax.Array,
    units_per_pixel: float,
    n: int,
    samples: int = 2,
) -> jax.Array:
    """Disks, drawn with pixel coverage estimated from ``samples × samples`` points per pixel.

    Args: as ``boxes``, with ``radius`` ([] or [K] world units) in place of half sizes.

    Returns:
        [n, n] float32 coverage in [0, 1].
    """
    x0, y0 = _pixel_edges(origin.astype(jnp.float32), units_per_pixel, n)
    offsets = (jnp.arange(samples, dtype=jnp.float32) + 0.5) / samples * units_per_pixel
    xs = (x0[:, None] + offsets[None, :]).reshape(-1)  # [n * s]
    ys = (y0[:, None] + offsets[None, :]).reshape(-1)
    r = jnp.broadcast_to(jnp.asarray(radius, jnp.float32), centers.shape[:1])
    dx2 = (xs[None, :] - centers[:, None, 0]) ** 2  # [K, n*s]
    dy2 = (ys[None, :] - centers[:, None, 1]) ** 2
    inside = (dy2[:, :, None] + dx2[:, None, :]) < (r[:, None, None] ** 2)  # [K, n*s, n*s]
    inside = jnp.any(inside & mask[:, None, None], axis=0)
    return inside.reshape(n, samples, n, samples).mean(axis=(1, 3))


def polyline(
    points: jax.Array,
    count: jax.Array,
    origin: jax.Array,
    units_per_pixel: float,
    n: int,
    samples_per_segment: int = 2,
) -> jax.Array:
    """A polyline through the first ``count`` points, as the pixels it passes through.

    Each segment is sampled at ``samples_per_segment`` evenly spaced points (plus the final
    point), so segments up to ``samples_per_segment`` pixels long draw as a continuous line.

    Args:
        points: [K, 2] float32 world (x, y).
        count: [] int32 valid points (0 draws nothing, 1 draws a dot).
        origin, units_per_pixel, n: the window, as in ``boxes``.
        samples_per_segment: static.

    Returns:
        [n, n] float32 in {0, 1}.
    """
    k = points.shape[0]
    t = jnp.arange(samples_per_segment, dtype=jnp.float32) / samples_per_segment
    start = points[:-1]
    end = points[1:]
    samples = start[:, None, :] + (end - start)[:, None, :] * t[None, :, None]  # [K-1, S, 2]
    seg_valid = jnp.arange(k - 1) < (count - 1)
    valid = jnp.concatenate([jnp.repeat(seg_valid, samples_per_segment), (jnp.arange(k) < count)])
    pts = jnp.concatenate([samples.reshape(-1, 2), points])
    pix = jnp.floor((pts - origin[None, :]) / units_per_pixel).astype(jnp.int32)
    inside = valid & jnp.all((pix >= 0) & (pix < n), axis=1)
    rows = jnp.where(inside, pix[:, 1], n)  # out-of-window points are dropped by the scatter
    cols = jnp.where(inside, pix[:, 0], n)
    return jnp.zeros((n, n), jnp.float32).at[rows, cols].set(1.0, mode="drop")


def to_uint8(coverage: jax.Array) -> jax.Array:
    """Coverage in [0, 1] -> uint8 0..255 (rounded)."""
    return jnp.round(jnp.clip(coverage, 0.0, 1.0) * 255).astype(jnp.uint8)
