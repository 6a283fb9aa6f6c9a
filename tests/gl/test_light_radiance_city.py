"""The light of a whole townscape against Radiance (rtrace -ab 1 on the same
geometry made black: direct sky + sun with shadows, as skypoint's sky_lux +
sun_lux), at points of the database `skypoint preprocess` makes of the README
demo's sample: arcades, overhangs, narrow gaps and shadow edges.

Tolerances: Radiance samples the hemisphere with -ad 8192 stratified rays per
point (~1 % noise where the whole sky is seen, more in shade) and its sun is
a deterministic source ray, so RADIANCE_SKY_REL_TOL (2 %) bounds the median
difference of a converged skypoint. The database has one jittered ray per
sky element and LOD's pooled residual, whose noise averages out over the
points: its median is held to the same 2 % and its total light, the sum
over the points, to 1 %.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from skypoint.backends import IlluminanceEngine
from skypoint.light.raycast import offset_origins
from skypoint.sky import sky_from_dict, split_sky
from skypoint.testing.radiance import rtrace_illuminance, write_black_mesh
from tolerances import RADIANCE_SKY_REL_TOL

from tolerances import TOWN_TOTAL_LIGHT_VS_RADIANCE_REL
from tolerances import GPU_SUN_DISAGREEMENT, GPU_VS_RADIANCE_MEDIAN, GPU_VS_RADIANCE_P95

N_POINTS = 300


@pytest.fixture(scope="module")
def town(tmp_path_factory):
    """(scene, sky, points, normals, database lux, Radiance lux) at N_POINTS
    random points of the townscape's database."""
    from skypoint.db import open_database
    from skypoint.preprocess import preprocess
    from skypoint.samples.townscape import townscape_sample

    d = tmp_path_factory.mktemp("town")
    s = townscape_sample()
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    preprocess(s.scene, s.path, d / "t.db", sky=sky, sky_toml=s.sky_toml)
    with open_database(d / "t.db") as db:
        c = db.read(["position", "normal", "sky_lux", "sun_lux"])
    idx = np.random.default_rng(0).choice(len(c["position"]), N_POINTS, replace=False)
    p, n = c["position"][idx].astype(np.float64), c["normal"][idx].astype(np.float64)
    mesh = write_black_mesh(s.scene.vertices, s.scene.triangles, d / "town.rad")
    # rays from the points skypoint's own rays start from (the normal offset),
    # so both see the same occluders at a wall's foot
    origins = offset_origins(p, n.astype(np.float32)).astype(np.float64)
    rad = rtrace_illuminance(sky, origins, n, octree_extra_files=[mesh])
    db_lux = c["sky_lux"][idx].astype(np.float64) + c["sun_lux"][idx]
    return s.scene, sky, p, n, db_lux, rad


def _rel(lux: np.ndarray, rad: np.ndarray) -> np.ndarray:
    ok = rad > 10.0   # lux: a point no sky reaches has no relative error
    return (lux - rad)[ok] / rad[ok]


@pytest.mark.gl
def test_converged_engine_matches_radiance_in_the_townscape(town):
    scene, sky, p, n, _, rad = town
    # 2000 elements, 16 jittered rays each: the sky's discretisation and the
    # visibility sampling converged (at 257 elements shaded points gain ~3 %)
    r = IlluminanceEngine(scene, split_sky(sky, elements=2000), sky.sun, backend="raycast", samples=16).evaluate(p, n)
    rel = _rel(r.sky_lux + r.sun_lux, rad)
    # measured: median 0.12 %, mean 0.36 %
    assert np.median(np.abs(rel)) <= RADIANCE_SKY_REL_TOL / 2
    assert np.mean(np.abs(rel)) <= RADIANCE_SKY_REL_TOL


@pytest.mark.gl
def test_the_database_light_matches_radiance_in_the_townscape(town):
    _, _, _, _, db_lux, rad = town
    rel = _rel(db_lux, rad)
    # measured: median 1.2-1.4 % (one ray per element, 257 elements); the
    # sum over the points within 0.1 %
    assert np.median(np.abs(rel)) <= RADIANCE_SKY_REL_TOL
    assert db_lux.sum() == pytest.approx(rad.sum(), rel=TOWN_TOTAL_LIGHT_VS_RADIANCE_REL)


@pytest.fixture(scope="module")
def heldout_boxes():
    """(held-out boxes, {sky name: (sky, sun)}, {sky name: Radiance lux}): a
    small version of bench/illuminance.py --heldout (issue 25)."""
    from pathlib import Path
    from tempfile import mkdtemp

    from skypoint.samples.heldout import heldout, skies

    sk = skies()
    h = heldout(HELDOUT_BOXES, HELDOUT_POINTS, seed=3)
    mesh = write_black_mesh(h.scene.vertices, h.scene.triangles, Path(mkdtemp()) / "b.rad")
    origins = offset_origins(h.points, h.normals.astype(np.float32)).astype(np.float64)
    rad = {k: rtrace_illuminance(sky, origins, h.normals, octree_extra_files=[mesh]) for k, (sky, _) in sk.items()}
    return h, sk, rad


HELDOUT_BOXES, HELDOUT_POINTS = 80, 200


@pytest.mark.gl
def test_shadow_maps_match_radiance_on_held_out_boxes(heldout_boxes):
    """Issue 25: the gpu backend against Radiance on random boxes it was not
    tuned on, for an overcast and a clear sky: median and p95 of |dE|/E within
    the issue's 1 % and 5 % (plus Radiance's own noise), and the sun's lit or
    shadowed state as the exact sun ray's at all but GPU_SUN_DISAGREEMENT."""
    h, sk, rad = heldout_boxes
    exact = None
    for name, (sky, sun) in sk.items():
        el = split_sky(sky, elements=471)
        r = IlluminanceEngine(h.scene, el, sun, backend="gpu").evaluate(h.points, h.normals)
        ok = rad[name] > 10.0
        rel = np.abs(r.sky_lux - rad[name])[ok] / rad[name][ok]
        assert np.median(rel) <= GPU_VS_RADIANCE_MEDIAN, name
        assert np.percentile(rel, 95) <= GPU_VS_RADIANCE_P95, name
        if sun is not None:
            exact = IlluminanceEngine(h.scene, el, sun, backend="raycast").evaluate(h.points, h.normals)
            wrong = (r.sun_lux > 0) != (exact.sun_lux > 0)
            assert wrong.mean() <= GPU_SUN_DISAGREEMENT
    assert exact is not None
