"""False-colour scale: lux maps to the palette position the legend says."""
from __future__ import annotations

import numpy as np

from skypoint.render.falsecolour import LEGEND_WIDTH, FalseColourScale, falsecolour_image, nice_maximum, palette


def test_scale_roundtrip_linear_and_log():
    lin = FalseColourScale(1000.0)
    log = FalseColourScale(1000.0, log_decades=2)
    lux = np.array([10.0, 100.0, 500.0, 1000.0])
    np.testing.assert_allclose(lin.value_at(lin.normalise(lux)), lux)
    np.testing.assert_allclose(log.value_at(log.normalise(lux)), lux)
    np.testing.assert_allclose(log.normalise([10.0, 100.0, 1000.0]), [0.0, 0.5, 1.0])


def test_nice_maximum_is_round_and_covers_the_data():
    rng = np.random.default_rng(0)
    lux = rng.uniform(0, 23_456, 10_000)
    m = nice_maximum(lux)
    assert m == 30_000
    assert nice_maximum(np.array([0.7])) == 0.8


def test_image_pixels_follow_the_palette():
    lux = np.array([[0.0, 500.0, 1000.0, np.nan]])
    img = falsecolour_image(lux, FalseColourScale(1000.0), legend=False)
    np.testing.assert_array_equal(img[0, :3], np.round(palette(np.array([0.0, 0.5, 1.0])) * 255).astype(np.uint8))
    assert np.all(img[0, 3] == 0)  # no geometry: black
    full = falsecolour_image(np.full((50, 40), 300.0), FalseColourScale(1000.0))
    assert full.shape == (50, 40 + LEGEND_WIDTH, 3)


def test_contours_mark_band_edges_only():
    lux = np.repeat(np.linspace(0, 999, 100)[None, :], 5, axis=0)
    img = falsecolour_image(lux, FalseColourScale(1000.0, steps=10), contours=True, legend=False)
    lit_columns = np.flatnonzero(img[2].sum(axis=1) > 0)
    assert len(lit_columns) == 9  # 10 bands -> 9 boundaries
