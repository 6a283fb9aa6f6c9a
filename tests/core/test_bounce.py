"""Interreflection (skypoint/light/bounce.py) against analytic enclosures.

A sphere with a hole at its top under a uniform sky is the uniform enclosure:
every point inside sees the hole's sky with the same view factor
f = A_cap / (4 pi R^2) = (1 - cos t0) / 2 (a sphere's form factor from any
point of it to any part of it is that part's share of its area), so the
direct light E_d = pi L f is the same everywhere and each bounce multiplies
it by rho F with F = 1 - f: E with N bounces is E_d sum_{k<=N} (rho F)^k,
E_d / (1 - rho F) in the limit. A vertical sensor above an endless ground
under a uniform sky gets rho pi L / 2 from the ground (half its view).
"""
from __future__ import annotations

import numpy as np
import pytest

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.light.bounce import Interreflection, check_bounces, surface_patches
from skypoint.light.illuminance import IlluminanceEngine
from skypoint.scene import make_scene
from skypoint.sky import sky_from_dict, split_sky
from tolerances import BOUNCE_ENCLOSURE_MEAN_REL, BOUNCE_GROUND_MEAN_REL, BOUNCE_POINT_NOISE_REL

L_SKY = 1000.0          # cd/m^2, uniform
RHO = 0.5
HOLE_DEG = 60.0         # the hole's half angle t0 seen from the centre


def uniform_sky():
    return sky_from_dict({"sky": {"type": "uniform", "zenith_luminance": L_SKY}})


def holed_sphere(radius: float = 10.0, rings: int = 36, segments: int = 72):
    """A UV sphere without its cap z > R cos t0, albedo RHO; (scene, inward
    points at the facet centres, inward normals)."""
    t = np.linspace(np.radians(HOLE_DEG), np.pi, rings + 1)
    p = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    v = radius * np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3)
    idx = np.arange(len(v)).reshape(rings + 1, segments)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    tri = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)])
    corners = v[tri]
    area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    tri = tri[area > 1e-9]                  # the bottom pole's degenerate triangles
    scene = make_scene(v, tri, albedo=np.full(3, RHO))
    centre = v[tri].mean(axis=1)
    inward = -centre / np.linalg.norm(centre, axis=1, keepdims=True)
    return scene, centre, inward


@pytest.fixture(scope="module")
def sphere():
    return holed_sphere()


@pytest.mark.parametrize("bounces", [1, 2, 3])
def test_the_holed_sphere_follows_the_bounce_series(sphere, bounces):
    scene, centre, inward = sphere
    sky = uniform_sky()
    pick = np.random.default_rng(0).choice(len(centre), 300, replace=False)
    p, n = centre[pick], inward[pick]
    direct = IlluminanceEngine(scene, split_sky(sky, elements=2000), None, samples=4).evaluate(p, n).sky_lux
    f = (1.0 - np.cos(np.radians(HOLE_DEG))) / 2.0
    e_d = np.pi * L_SKY * f
    # the direct light is the same everywhere inside (the uniform enclosure), as the series assumes
    assert abs(np.mean(direct) / e_d - 1.0) < BOUNCE_ENCLOSURE_MEAN_REL
    bounce = Interreflection(scene, sky, bounces)
    try:
        indirect = bounce.indirect(p, n)
    finally:
        bounce.close()
    series = sum((RHO * (1.0 - f)) ** k for k in range(1, bounces + 1))
    ratio = indirect / e_d
    assert abs(np.mean(ratio) / series - 1.0) < BOUNCE_ENCLOSURE_MEAN_REL
    assert np.percentile(np.abs(ratio / series - 1.0), 95) < BOUNCE_POINT_NOISE_REL


def test_a_vertical_sensor_gets_half_the_lit_ground():
    g = 2000.0
    scene = make_scene([[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]], [[0, 1, 2], [0, 2, 3]],
                       albedo=np.full(3, 0.3))
    rng = np.random.default_rng(1)
    p = np.column_stack([rng.uniform(-20, 20, 200), rng.uniform(-20, 20, 200), np.full(200, 1.5)])
    az = rng.uniform(0, 2 * np.pi, 200)
    n = np.column_stack([np.cos(az), np.sin(az), np.zeros(200)])
    bounce = Interreflection(scene, uniform_sky(), 2)
    try:
        e = bounce.indirect(p, n)
    finally:
        bounce.close()
    # the ground sees only sky: the second bounce adds nothing
    expected = 0.3 * np.pi * L_SKY * 0.5
    assert abs(np.mean(e) / expected - 1.0) < BOUNCE_GROUND_MEAN_REL
    assert np.percentile(np.abs(e / expected - 1.0), 95) < BOUNCE_POINT_NOISE_REL


def test_only_hit_patches_are_lit_and_a_long_ground_is_split_finely():
    g = 500.0
    scene = make_scene([[-g, -g, 0], [g, -g, 0], [g, g, 0]], [[0, 1, 2]])
    patches = surface_patches(scene, spacing=1.0)
    assert patches.level[0] == int(np.ceil(np.sqrt(2) * 2 * g))
    bounce = Interreflection(scene, uniform_sky(), 1)
    try:
        bounce.indirect(np.array([[10.0, -100.0, 1.0]]), np.array([[0.0, 1.0, 0.0]]))
        # one point's rays light at most one patch side each, of the triangle's millions of slots
        assert 0 < bounce.patches_lit <= defaults.BOUNCE.gather_rays < patches.n_slots // 1000
    finally:
        bounce.close()


@pytest.mark.parametrize("bad", [-1, 9, 1.5, True, "2"])
def test_bounces_outside_the_sane_range_are_refused(bad):
    with pytest.raises(InputError, match=r"--bounces: bounces must be a whole number from 0 \(direct light only\) "
                                         r"to 8"):
        check_bounces(bad)


def test_the_colouring_key_changes_with_bounces_only_past_zero():
    from skypoint.preprocess.colour import colouring_key

    base = colouring_key("sky", True, 1.0, 471, None)
    assert colouring_key("sky", True, 1.0, 471, None, bounces=0) == base
    assert colouring_key("sky", True, 1.0, 471, None, bounces=1) != base
    assert colouring_key("sky", True, 1.0, 471, None, bounces=2) != colouring_key("sky", True, 1.0, 471, None,
                                                                                   bounces=1)
