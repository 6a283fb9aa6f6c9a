"""Backend against backend and LOD on against off (paper §3.2-3.3), plus the
shadow-map bias cases: a thin wall must not leak, flat ground must not
self-shadow."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from skypoint.backends import IlluminanceEngine
from skypoint.light.viewpoints import points_from_path
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import make_sky, make_sun, sky_from_dict, split_sky
from helpers import CITIES, ground, merge
from tolerances import F32_CHAIN_REL, F32_LUX_ABS, F32_REL


@pytest.fixture(scope="module")
def boxes():
    s = boxes_sample(3000, seed=2)
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    vp = points_from_path(s.scene, s.path, stride=32, frames=10)
    return s.scene, split_sky(sky, elements=471), sky.sun, vp


def sun_edge_free(scene, sun, points, normals, texel):
    """Points whose raycast sun visibility is the same for sun directions
    tilted by one shadow texel at 50 m (texel/50 rad) four ways: away from edges."""
    from skypoint.light.raycast import offset_origins
    from skypoint.light.rays import ray_caster

    rv = ray_caster(scene)
    o = offset_origins(points, normals)
    lit = normals @ sun.direction > 0
    basis = np.linalg.svd(sun.direction[None])[2][1:]
    results = [rv.sun(o, sun.direction, lit)]
    for a in (basis[0], -basis[0], basis[1], -basis[1]):
        d = sun.direction + a * texel / 50.0
        results.append(rv.sun(o, d / np.linalg.norm(d), lit))
    return np.all(np.array(results) == results[0], axis=0)


def compare(scene, elements, sun, points, normals, **gpu_options):
    # both backends sample 4 directions per element, so each one's own sampling
    # noise (several % per point with one direction) stays under the 1 % asked
    ray = IlluminanceEngine(scene, elements, sun, backend="raycast", samples=16).evaluate(points, normals)
    eng = IlluminanceEngine(scene, elements, sun, backend="gpu", samples=4, **gpu_options)
    gpu = eng.evaluate(points, normals)
    texel = float(np.median(eng.visibility.texel_sizes))
    eng.close()
    rel = np.abs(gpu.sky_lux - ray.sky_lux) / np.maximum(ray.sky_lux, 1e-9)
    clean = sun_edge_free(scene, sun, points, normals, 2 * texel)
    agree = (gpu.sun_lux > 0) == (ray.sun_lux > 0)
    return rel, agree[clean], clean.mean()


@pytest.mark.gl
def test_backends_agree_on_boxes(boxes):
    scene, el, sun, vp = boxes
    rel, agree, clean = compare(scene, el, sun, vp.points, vp.normals)
    # issue 4: median sky difference <= 1 %, >= 99 % sun agreement off edges
    assert np.median(rel) <= 0.01
    assert agree.mean() >= 0.99 and clean > 0.8


@pytest.mark.gl
def test_backends_agree_on_rotterdam():
    from skypoint.scene import load_scene

    scene = load_scene(CITIES / "rotterdam" / "rotterdam.obj")
    rng = np.random.default_rng(7)
    # 1500 points on upward and outward faces (not the buildings' bottom faces)
    # in a 240 m square of the city centre
    normals = scene.face_normals
    centre = scene.corners.mean(axis=1)[:, :2]
    ok = (normals[:, 2] > -0.5) & np.all(np.abs(centre - np.median(centre, axis=0)) < 120.0, axis=1)
    tri = rng.choice(np.flatnonzero(ok), 1500, p=scene.areas[ok] / scene.areas[ok].sum())
    u, v = rng.uniform(size=(2, 1500))
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    c = scene.corners[tri]
    pts = c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(40.0, 150.0, 75000.0))
    # regions of <= 400 points: ~60 m across here, ~0.25 m texels at 256^2
    rel, agree, clean = compare(scene, split_sky(sky, elements=471), sky.sun, pts, normals[tri], max_points=400)
    assert np.median(rel) <= 0.01
    assert agree.mean() >= 0.99 and clean > 0.8


@pytest.mark.gl
def test_lod_on_off_agree_on_the_boxes_database(tmp_path):
    """Issue 4: LOD on vs off on the boxes sample, mean |dE|/E <= 1 % with the
    default mu, on the database `skypoint preprocess` makes of it (705k
    points: the pooled residual pools over them). LOD off is the sum over
    every element, converged (16 jittered rays per element): with one ray per
    element it is itself ~1.4 % from that sum, noise the pooled residual
    does not share (it keeps 2 elements), so a comparison with it would
    measure LOD off's noise (~1.6 %)."""
    from skypoint.db import open_database
    from skypoint.preprocess import preprocess

    s = boxes_sample()
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    rep = preprocess(s.scene, s.path, tmp_path / "b.db", sky=sky, sky_toml=s.sky_toml, elements=471)
    with open_database(tmp_path / "b.db") as db:
        c = db.read(["position", "normal", "sky_lux", "sun_lux", "elements_used"])
    sub = np.sort(np.random.default_rng(0).choice(len(c["position"]), 5000, replace=False))
    p, n = c["position"][sub].astype(np.float64), c["normal"][sub].astype(np.float64)
    el = split_sky(sky, elements=471)
    ref = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast", samples=16).evaluate(p, n)
    off = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast").evaluate(p, n)

    def err(sky_lux: np.ndarray) -> float:
        return float(np.mean(np.abs(sky_lux - ref.sky_lux) / ref.sky_lux))

    on = c["sky_lux"][sub].astype(np.float64)
    # measured 0.74 % here, LOD off 1.41 % (all points: 0.72 / 1.42 %, bench/lod_pooled.py)
    assert err(on) <= 0.01
    assert err(on) < err(off.sky_lux)
    assert rep.points > 600_000 and c["elements_used"].mean() < 0.1 * off.elements_used.mean()
    # the sun is cast exactly either way (float32 storage)
    np.testing.assert_allclose(c["sun_lux"][sub], off.sun_lux, rtol=F32_REL, atol=F32_LUX_ABS)


@pytest.mark.gl
def test_thin_wall_does_not_leak_and_ground_does_not_self_shadow():
    # a single-sided 0 m thick wall, 10 m high along x, the sun low in the south
    wall_v = np.array([[-50, 0, 0], [50, 0, 0], [50, 0, 10], [-50, 0, 10.0]])
    scene = merge(ground(200.0), (wall_v, np.array([[0, 1, 2], [0, 2, 3]])))
    sun = make_sun(30.0, 180.0, 50000.0)
    el = split_sky(make_sky("uniform", zenith_luminance=1000.0), elements=145)
    x = np.linspace(-40, 40, 41)
    # north of the wall: shadow reaches 10 / tan(30 deg) = 17.3 m; points 0.5-15 m away
    shade = np.array([[xi, yi, 0.0] for xi in x for yi in (0.5, 1.0, 5.0, 15.0)])
    # open ground far from the wall (south and far east): fully sunlit, whole sky
    open_ = np.array([[xi, yi, 0.0] for xi in x for yi in (-60.0, -90.0)] + [[150.0, 150.0, 0.0]])
    eng = IlluminanceEngine(scene, el, sun, backend="gpu")
    r = eng.evaluate(np.vstack([shade, open_]), np.tile([0, 0, 1.0], (len(shade) + len(open_), 1)))
    assert np.all(r.sun_lux[:len(shade)] == 0.0)
    # open ground: exactly DNI sin(alt) and the wall's small view factor only
    np.testing.assert_allclose(r.sun_lux[len(shade):], 50000.0 * 0.5, rtol=F32_CHAIN_REL)
    # the far point: the whole sky but the wall's sliver on the horizon (0.07 %
    # by 16 exact rays per element), which a horizon element's few jittered
    # maps see as a share of the element: within 0.2 %
    assert np.all(r.sky_lux[-1:] >= 0.998 * np.pi * 1000.0)
    assert np.all(r.sky_lux[-1:] <= np.pi * 1000.0 * (1 + F32_CHAIN_REL))


def test_sampled_residual_beats_scaled_ambient_at_equal_mu(boxes):
    # mu = white/4 (the sampled residual's default) evaluates ~240 of ~420 elements a
    # point one by one: sampling the rest keeps |dE|/E under 1 % (measured
    # 0.40 %), the ambient scaled by the kept elements' visibility is far off
    # (10.7 %; the paper's plain unshadowed ambient 16.7 %)
    scene, el, sun, vp = boxes
    off = IlluminanceEngine(scene, el, sun, backend="raycast").evaluate(vp.points, vp.normals)
    errors = {}
    for residual in ("sampled", "scaled"):
        eng = IlluminanceEngine(scene, el, sun, backend="raycast", residual=residual)
        eng.mu = IlluminanceEngine(scene, el, sun, backend="raycast", residual="sampled").mu
        on = eng.evaluate(vp.points, vp.normals, vp.lod)
        errors[residual] = np.mean(np.abs(on.sky_lux - off.sky_lux) / off.sky_lux)
        assert on.elements_used.mean() < 0.7 * off.elements_used.mean()
    assert errors["sampled"] < 0.25 * errors["scaled"]
    assert errors["sampled"] < 0.01


@pytest.mark.parametrize("residual", ["sampled", "pooled"])
def test_mu_sets_how_many_elements_lod_keeps(boxes, residual):
    """A larger mu keeps fewer elements (the engine's mu, not a default, on every residual estimator)."""
    from skypoint.light.lod import exposure_white

    scene, el, sun, vp = boxes
    eng = IlluminanceEngine(scene, el, sun, backend="raycast", residual=residual)
    white = exposure_white(el, sun)
    used = []
    for frac in (1 / 64, 1 / 4, 4.0):
        eng.mu = frac * white
        used.append(eng.evaluate(vp.points, vp.normals, vp.lod).elements_used.mean())
    assert used[0] > used[1] > used[2]
