"""Illuminance against analytic answers, both backends (paper §3.1-3.2).

Tolerances: ILLUMINANCE_ANALYTIC_REL_TOL (1 %) is the sampling budget; the
element split itself is exact for planes that see whole elements (the
illuminance-vector directions of skypoint/sky/elements.py) and within 0.1 % for
a vertical plane at 471 elements (elements it cuts).
"""
from __future__ import annotations

import numpy as np
import pytest

from skypoint.backends import IlluminanceEngine, compute_illuminance
from skypoint.sky import make_sky, make_sun, split_sky
from tolerances import ILLUMINANCE_ANALYTIC_REL_TOL as TOL
from helpers import (box, canyon, canyon_end_error, corner_view_factor, far_triangle, ground, merge,
                     roof_with_opening)
from tolerances import F32_REL, F64_REL, F64_SUM_REL, ROOF_OPENING_REL, VIEW_FACTOR_LIMIT_ABS

BACKENDS = ["raycast", pytest.param("gpu", marks=pytest.mark.gl)]
L = 1000.0   # cd/m^2


@pytest.fixture(scope="module")
def uniform():
    return split_sky(make_sky("uniform", zenith_luminance=L), elements=471)


@pytest.mark.parametrize("backend", BACKENDS)
def test_unobstructed_horizontal_and_vertical(backend, uniform):
    pts = np.array([[0, 0, 0.0], [1, 2, 0.0], [0, 0, 0.0]])
    nrm = np.array([[0, 0, 1.0], [0, 0, 1.0], [np.sin(0.3), np.cos(0.3), 0.0]])
    r = compute_illuminance(far_triangle(), uniform, None, pts, nrm, backend=backend)
    # uniform sky: pi L on a horizontal plane, pi L / 2 on a vertical one (no ground light)
    np.testing.assert_allclose(r.sky_lux, [np.pi * L, np.pi * L, np.pi * L / 2], rtol=TOL)
    assert np.all(r.sun_lux == 0) and np.all(r.elements_used > 0)
    # sky_rgb carries the same lux (colours have luminance 1)
    np.testing.assert_allclose(r.sky_rgb @ [0.2126, 0.7152, 0.0722], r.sky_lux, rtol=F64_SUM_REL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_cie_type5_horizontal_equals_its_integral(backend):
    sky = make_sky(5, horizontal_illuminance=12000.0, sun=make_sun(30.0, 180.0, 0.0))
    el = split_sky(sky, elements=471)
    r = compute_illuminance(far_triangle(), el, sky.sun, np.zeros((1, 3)), np.array([[0, 0, 1.0]]), backend=backend)
    assert r.sky_lux[0] == pytest.approx(12000.0, rel=TOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ratio", [0.5, 1.0, 2.0])
def test_street_canyon_floor_centre(backend, ratio, uniform):
    height = 10.0
    width, half = ratio * height, 40 * height
    # 400 m either way: the finite length changes the view factor by < 0.1 %
    assert canyon_end_error(width, height, half) < 1e-3
    expected = np.pi * L * width / np.sqrt(width**2 + 4 * height**2)
    # 16 visibility samples per element: the strip's edge elements are partly
    # visible, and one sample each would leave several % of sampling noise
    r = compute_illuminance(canyon(width, height, half), uniform, None, np.array([[0.0, 0.0, 0.0]]),
                            np.array([[0, 0, 1.0]]), backend=backend, samples=16)
    assert r.sky_lux[0] == pytest.approx(expected, rel=TOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("opening", [(4.0, 4.0, 3.0), (2.0, 6.0, 4.0)])
def test_sky_component_through_a_roof_opening(backend, opening):
    """The configuration of CIE 171:2006's roof-opening cases: a horizontal
    point under an unglazed rectangular opening a x b in a roof h above it
    sees the uniform sky through it only, E = pi L F with F the opening's view
    factor (corner rectangles superposed). 2 % is the issue's tolerance; the
    opening's edges cut elements, so 2000 elements and several rays each keep
    the sampling error near 0.5 % (measured <= 0.2 % raycast, 0.7 % gpu)."""
    a, b, h = opening
    assert corner_view_factor(1e7, 1e7, 1.0) == pytest.approx(0.25, abs=VIEW_FACTOR_LIMIT_ABS)   # a quarter of the sky
    scene = roof_with_opening(a / 2, b / 2, h, 100 * h)      # 300-400 m roof: < 1e-4 of the sky past it
    el = split_sky(make_sky("uniform", zenith_luminance=L), elements=2000)
    pts = np.array([[0.0, 0.0, 0.0], [a / 2, b / 2, 0.0]])   # under the centre, under a corner
    want = np.pi * L * np.array([4 * corner_view_factor(a / 2, b / 2, h), corner_view_factor(a, b, h)])
    r = compute_illuminance(scene, el, None, pts, np.array([[0, 0, 1.0]] * 2), backend=backend,
                            samples=16 if backend == "raycast" else 4)
    np.testing.assert_allclose(r.sky_lux, want, rtol=ROOF_OPENING_REL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_sun_on_plane_and_in_the_shadow_of_a_box(backend, uniform):
    sun = make_sun(35.0, 200.0, 80000.0)
    scene = merge(ground(200.0), box((-5, -5, 0), (5, 5, 20)))
    # north-east of the box, away from the sun (azimuth 200 deg: south-south-west)
    d = sun.direction
    behind = -np.array([d[0], d[1], 0]) / np.hypot(d[0], d[1])
    pts = np.array([[60.0, 60.0, 0.0], *(behind * s + [0, 0, 0] for s in (8.0, 15.0))])
    r = compute_illuminance(scene, uniform, sun, pts, np.tile([0, 0, 1.0], (3, 1)), backend=backend)
    # open ground: DNI sin(alt); ground 8-15 m behind a 20 m box: shadow (reaches 28 m)
    assert r.sun_lux[0] == pytest.approx(80000.0 * np.sin(np.radians(35.0)), rel=F32_REL)
    assert np.all(r.sun_lux[1:] == 0.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_engine_is_reusable_and_independent_of_chunking(backend, uniform):
    rng = np.random.default_rng(5)
    scene = canyon(10.0, 10.0, 100.0)
    pts = np.column_stack([rng.uniform(-50, 50, 300), rng.uniform(-4.5, 4.5, 300), np.zeros(300)])
    nrm = np.tile([0, 0, 1.0], (300, 1))
    eng = IlluminanceEngine(scene, uniform, None, backend=backend)
    whole = eng.evaluate(pts, nrm)
    parts = [eng.evaluate(pts[s:s + 70], nrm[s:s + 70]) for s in range(0, 300, 70)]
    eng.close()
    joined = np.concatenate([p.sky_lux for p in parts])
    if backend == "raycast":
        # the raycast samples depend on the point alone: equal up to float summation order
        np.testing.assert_allclose(joined, whole.sky_lux, rtol=F64_REL)
    else:
        # shadow maps are fitted per region: an element whose direction grazes a
        # wall top flips with the texel grid (~0.3 m texels over this 100 m
        # region, ~13 lux each), so points differ by a few elements but the
        # errors have no sign: the mean agrees within 0.5 %
        rel = (joined - whole.sky_lux) / whole.sky_lux
        assert abs(rel.mean()) < 0.005 and np.median(np.abs(rel)) < 0.02


@pytest.mark.gl
def test_view_regions_match_grid_regions(uniform):
    # the still renderer's strategy (paper Fig. 4: near and far regions from the eye)
    sun = make_sun(35.0, 200.0, 80000.0)
    scene = merge(ground(200.0), box((-5, -5, 0), (5, 5, 20)))
    rng = np.random.default_rng(8)
    pts = np.column_stack([rng.uniform(-60, 60, (400, 2)), np.zeros(400)])
    nrm = np.tile([0, 0, 1.0], (400, 1))
    grid = compute_illuminance(scene, uniform, sun, pts, nrm, backend="gpu")
    view = compute_illuminance(scene, uniform, sun, pts, nrm, backend="gpu", regions="view",
                               viewer=np.array([0.0, -80.0, 1.6]), n_regions=2)
    # the same shadows up to texels at the box's shadow edge (< 2 % of points)
    assert np.mean((grid.sun_lux > 0) != (view.sun_lux > 0)) < 0.02
    assert np.median(np.abs(view.sky_lux / grid.sky_lux - 1)) < 0.01
