import jax.numpy as jnp
import numpy as np

from rtmr.core import raster


def test_box_coverage_is_exact_area():
    # a 4x4 box centred at (5, 5) in a window of 1-unit pixels from (0, 0): covers [3, 7) x [3, 7)
    img = raster.boxes(jnp.array([[5.0, 5.0]]), jnp.array([2.0, 2.0]), jnp.array([True]), jnp.zeros(2), 1.0, 10)
    assert float(img.sum()) == 16.0
    assert float(img[3:7, 3:7].min()) == 1.0
    # half a pixel off the grid: same area, spread over 5 pixels per axis
    img = raster.boxes(jnp.array([[5.5, 5.0]]), jnp.array([2.0, 2.0]), jnp.array([True]), jnp.zeros(2), 1.0, 10)
    assert float(img.sum()) == 16.0 and float(img[3, 3]) == 0.5
    # masked out
    img = raster.boxes(jnp.array([[5.0, 5.0]]), jnp.array([2.0, 2.0]), jnp.array([False]), jnp.zeros(2), 1.0, 10)
    assert float(img.sum()) == 0.0


def test_disk_area_is_close_to_pi_r_squared():
    img = raster.disks(jnp.array([[16.0, 16.0]]), 6.0, jnp.array([True]), jnp.zeros(2), 1.0, 32, samples=4)
    assert abs(float(img.sum()) - np.pi * 36) < 3.0
    assert float(img[16, 16]) == 1.0 and float(img[0, 0]) == 0.0


def test_polyline_is_continuous_and_clipped_to_the_window():
    pts = jnp.array([[0.5, 0.5], [6.5, 0.5], [6.5, 4.5], [20.5, 4.5]], jnp.float32)
    img = np.asarray(raster.polyline(pts, jnp.int32(4), jnp.zeros(2), 1.0, 10, samples_per_segment=16))
    assert img[0, :7].all() and img[:5, 6].all() and img[4, 6:].all()
    assert img.sum() == 7 + 4 + 3  # no pixel drawn outside the path, nothing beyond the window
    assert raster.polyline(pts, jnp.int32(0), jnp.zeros(2), 1.0, 10).sum() == 0


def test_to_uint8():
    np.testing.assert_array_equal(np.asarray(raster.to_uint8(jnp.array([0.0, 0.5, 1.0, 2.0]))), [0, 128, 255, 255])
