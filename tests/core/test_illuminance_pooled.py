"""The pooled LOD residual (skypoint/light/pooled.py) against physics and
against the other ways of evaluating the same light.

Tolerances: ILLUMINANCE_ANALYTIC_REL_TOL (1 %) for analytic answers, as in
test_illuminance_analytic.py; the pooled estimate is compared with LOD off
(one jittered ray per element) by how far each is from a converged reference,
since LOD off's own sampling noise (~1.6 % on the boxes) is larger than what
pooling changes.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from skypoint.errors import InputError
from skypoint.backends import IlluminanceEngine
from skypoint.light.lod import unique_rows
from skypoint.backends import default_residual
from skypoint.light.pooled import plane_key, pooled_fraction, sample_at_point
from skypoint.light.result import LodInputs
from skypoint.light.viewpoints import points_from_path
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import make_sky, sky_from_dict, split_sky
from tolerances import ILLUMINANCE_ANALYTIC_REL_TOL as TOL
from helpers import canyon, far_triangle
from tolerances import F32_REL, RAY_ENGINE_LOD_ERROR_REL

L = 1000.0   # cd/m^2


@pytest.fixture(scope="module")
def uniform():
    return split_sky(make_sky("uniform", zenith_luminance=L), elements=471)


def axis_points(n: int = 3000, half: float = 15.0):
    """n ground points 1 cm apart along the x axis, facing up, with LOD inputs
    of a point seen from 20 m (LOD drops all but the brightest elements)."""
    pts = np.column_stack([np.linspace(-half, half, n), np.zeros(n), np.zeros(n)])
    return pts, np.tile([0, 0, 1.0], (n, 1)), LodInputs(np.full(n, 20.0), np.full(n, 1e-4), np.full(n, 0.5))


@pytest.fixture(scope="module")
def dense_boxes():
    """A small boxes scene with database-like point density (every 4th pixel)."""
    s = boxes_sample(3000, seed=2)
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    return s.scene, split_sky(sky, elements=471), sky.sun, points_from_path(s.scene, s.path, stride=4, frames=4)


def test_pooled_open_plane_is_exact(uniform):
    pts, nrm, lod = axis_points()
    r = IlluminanceEngine(far_triangle(), uniform, None, backend="raycast", residual="pooled").evaluate(pts, nrm, lod)
    # every residual ray sees the sky: the pooled fraction is 1, the sum pi L
    np.testing.assert_allclose(r.sky_lux, np.pi * L, rtol=F32_REL)
    assert np.all((r.elements_used >= 2) & (r.elements_used <= 8))   # the 2 brightest, ties kept


def test_pooled_canyon_floor_is_unbiased_and_less_noisy_than_lod_off(uniform):
    height = width = 10.0
    expected = np.pi * L * width / np.sqrt(width**2 + 4 * height**2)
    pts, nrm, lod = axis_points()
    eng = IlluminanceEngine(canyon(width, height, 400.0), uniform, None, backend="raycast", residual="pooled")
    off, on = eng.evaluate(pts, nrm), eng.evaluate(pts, nrm, lod)
    # every point on the axis has the same view factor: the mean is the view
    # factor within the sampling budget, and pooling the residual over the
    # window leaves each point nearer to it than one ray per element does
    assert on.sky_lux.mean() == pytest.approx(expected, rel=TOL)
    err_on, err_off = (np.abs(r.sky_lux / expected - 1) for r in (on, off))
    assert np.percentile(err_on, 95) < np.percentile(err_off, 95)


def test_pooled_is_no_farther_from_a_converged_reference_than_lod_off(dense_boxes):
    scene, el, sun, vp = dense_boxes
    sub = np.sort(np.random.default_rng(0).choice(len(vp.points), 3000, replace=False))
    ref = IlluminanceEngine(scene, el, sun, backend="raycast", samples=16).evaluate(vp.points[sub], vp.normals[sub])
    eng = IlluminanceEngine(scene, el, sun, backend="raycast", residual="pooled")
    off, on = eng.evaluate(vp.points, vp.normals), eng.evaluate(vp.points, vp.normals, vp.lod)

    def err(r) -> float:
        return float(np.mean(np.abs(r.sky_lux[sub] - ref.sky_lux) / ref.sky_lux))

    # 1.63 % (LOD off) against 1.24 % (pooled) when this was written
    assert err(on) <= err(off)
    # most points pool (keeping their 2 brightest elements, ties kept); those
    # with few neighbours take the sampled residual (16 and more kept)
    assert np.median(on.elements_used) <= 8
    np.testing.assert_array_equal(on.sun_lux, off.sun_lux)


def test_pooled_packet_loop_matches_the_buffered_path(dense_boxes, monkeypatch):
    scene, el, sun, vp = dense_boxes
    fused = IlluminanceEngine(scene, el, sun, backend="raycast", residual="pooled")
    assert fused.visibility.fused
    a = fused.evaluate(vp.points, vp.normals, vp.lod)
    monkeypatch.setenv("SKYPOINT_RAY_ENGINE", "open3d")
    buffered = IlluminanceEngine(scene, el, sun, backend="raycast", residual="pooled")
    assert not buffered.visibility.fused
    b = buffered.evaluate(vp.points, vp.normals, vp.lod)
    # the same rays and samples; E_i formed in the loop may round a tie at the
    # threshold the other way: that point moves by about one element's share,
    # its window's points by a window's share of one sample
    rel = np.abs(a.sky_lux - b.sky_lux) / b.sky_lux
    assert np.median(rel) < 1e-6 and np.mean(rel) < 1e-5 and rel.max() < 0.01


@pytest.mark.parametrize("residual", ["sampled", "pooled"])
def test_lod_with_several_samples_per_element(dense_boxes, residual, monkeypatch):
    """More samples per element bring LOD nearer the converged reference, on
    both ray engines: a sampled element's weight (the threshold) applies to
    its visible fraction, not to 'any sample visible'."""
    scene, el, sun, vp = dense_boxes
    sub = slice(0, 8000)
    pts, nrm = vp.points[sub], vp.normals[sub]
    lod = LodInputs(vp.lod.distance[sub], vp.lod.footprint[sub], vp.lod.cos_view[sub])
    ref = IlluminanceEngine(scene, el, sun, backend="raycast", samples=16).evaluate(pts, nrm)

    def err(samples: int) -> float:
        r = IlluminanceEngine(scene, el, sun, backend="raycast", residual=residual, samples=samples).evaluate(pts, nrm,
                                                                                                          lod)
        return float(np.mean(np.abs(r.sky_lux - ref.sky_lux) / ref.sky_lux))

    packets = (err(1), err(4))
    monkeypatch.setenv("SKYPOINT_RAY_ENGINE", "open3d")
    buffered = (err(1), err(4))
    # measured: sampled 1.77 -> 0.83 %, pooled 1.68 -> 0.98 % (before the fix, 4 samples gave 3.3 %)
    for one, four in (packets, buffered):
        assert four < 0.75 * one
    assert buffered == pytest.approx(packets, rel=RAY_ENGINE_LOD_ERROR_REL)


def test_pooled_fraction_pools_one_plane_within_reach():
    pts = np.array([[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [5.0, 0, 0], [0.1, 0, 0]], float)
    nrm = np.array([[0, 0, 1]] * 4 + [[1, 0, 0]], float)
    vis = np.array([1.0, 0.0, 1.0, 0.0, 2.0])
    cast = np.array([1.0, 1.0, 1.0, 1.0, 4.0])
    f, count = pooled_fraction(pts, nrm, vis, cast, window=9, reach=0.5)
    # the first three pool with each other (2 of 3); the far point and the
    # other orientation only with themselves
    np.testing.assert_allclose(f, [2 / 3, 2 / 3, 2 / 3, 0.0, 0.5])
    np.testing.assert_array_equal(count, [3, 3, 3, 1, 1])
    # a guide keeps the middle point (0.9) apart from its neighbours (0.1)
    f, count = pooled_fraction(pts, nrm, vis, cast, 9, 0.5, guide=np.array([0.1, 0.9, 0.1, 0.1, 0.1]),
                               tolerance=0.25)
    np.testing.assert_allclose(f, [1.0, 0.0, 1.0, 0.0, 0.5])
    np.testing.assert_array_equal(count, [2, 1, 2, 1, 1])
    assert np.isnan(pooled_fraction(pts[:1], nrm[:1], np.zeros(1), np.zeros(1), 9, 0.5)[0][0])
    assert plane_key(nrm)[0] != plane_key(nrm)[4]


def test_pooled_fraction_weighs_neighbours_by_the_biweight_of_their_distance():
    pts = np.array([[0, 0, 0], [0.25, 0, 0], [0.5, 0, 0]], float)
    nrm = np.tile([0, 0, 1.0], (3, 1))
    vis, cast = np.array([1.0, 0.0, 0.0]), np.ones(3)
    f, weight = pooled_fraction(pts, nrm, vis, cast, window=9, reach=0.5, kernel=True)
    # w(r) = (1 - r^2 / 0.5^2)^2: 1 at 0, 0.5625 at 0.25 m, 0 at the reach
    w = 0.5625
    np.testing.assert_allclose(weight, [1 + w, 1 + 2 * w, 1 + w])
    np.testing.assert_allclose(f, [1 / (1 + w), w / (1 + 2 * w), 0.0])


def test_points_the_pool_does_not_serve_are_sampled_at_the_point():
    weight = np.array([10.0, 10.0, 3.9, 10.0])
    visible = np.array([0.0, 5.0, 5.0, 0.0])
    cast = np.array([7.0, 7.0, 7.0, 0.0])
    # a dark point (none of its rays visible), one in a light window, a
    # lone one, one that cast no residual ray (its kept fraction serves)
    np.testing.assert_array_equal(sample_at_point(weight, visible, cast), [True, False, True, False])


def test_auto_residual_pools_with_one_sample_and_samples_with_several():
    assert default_residual("raycast") == default_residual("raycast", 1) == "pooled"
    assert default_residual("raycast", 16) == "sampled"
    assert default_residual("gpu", 1) == "scaled"


def test_unique_rows_matches_numpy():
    rng = np.random.default_rng(1)
    a = (rng.integers(0, 6, (5000, 3)) / 5.0).astype(np.float32)
    uniq, first, inverse = unique_rows(a)
    ref = np.unique(a, axis=0)
    assert len(uniq) == len(ref)
    np.testing.assert_array_equal(uniq[inverse], a)
    np.testing.assert_array_equal(a[first], uniq)


@pytest.mark.gl
def test_pooled_needs_the_raycast_backend(uniform):
    with pytest.raises(InputError, match="pooled LOD residual needs the raycast backend"):
        IlluminanceEngine(far_triangle(), uniform, None, backend="gpu", residual="pooled")
