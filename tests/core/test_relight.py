"""The stored sky basis and relighting (no GL): the basis' cells, relit light
against analytic values and against direct no-LOD light for several CIE
skies, the sun's shadow against a direct colouring's, the database stage's
resumption and its bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import canyon, canyon_end_error, far_triangle
from helpers.relight import make_relight_db, street_scene, surface_points
from tolerances import (F64_SUM_REL, RELIT_BIAS_REL, RELIT_OPEN_REL, RELIT_SVF_REL, RELIT_VS_DIRECT_MEAN_REL,
                        SUN_LIT_DISAGREEMENT)

from skypoint import defaults
from skypoint.light.sky_basis import sky_basis
from skypoint.sky import make_sky
from skypoint.sky.model import make_sun
from skypoint.testing.relight_compare import direct_light, errors, lit_disagreement, relit_light, visibility_of

BASIS = sky_basis(defaults.RELIGHT.cells, defaults.RELIGHT.bits)


@pytest.mark.parametrize("cells", [3, 100, 576, 2048])
def test_basis_cells_have_equal_solid_angle_and_tile_the_hemisphere(cells):
    b = sky_basis(cells, 2)
    z0, z1, a0, a1 = b.bounds.T
    omega = (np.cos(z0) - np.cos(z1)) * (a1 - a0)
    assert len(b.bounds) == cells == b.rings.sum()
    np.testing.assert_allclose(omega, 2 * np.pi / cells, rtol=F64_SUM_REL)
    assert z0[0] == 0.0 and np.isclose(z1.max(), np.pi / 2)


def test_default_basis_fits_256_bytes_a_point():
    assert BASIS.bytes_per_point <= 256
    assert BASIS.samples == (1 << BASIS.bits) - 1


@pytest.mark.parametrize("sky_type", [1, 5, 9, 12, 15])
def test_unobstructed_points_relit_to_the_sky_integral(sky_type):
    sky = make_sky(sky_type, horizontal_illuminance=10000.0, sun=make_sun(30.0, 150.0, 0.0))
    scene = far_triangle()
    up = np.tile([0.0, 0.0, 1.0], (50, 1))
    pts = np.random.default_rng(0).uniform(-5, 5, (50, 3))
    light = relit_light(scene, sky, BASIS, visibility_of(scene, BASIS, pts, up), pts, up)
    np.testing.assert_allclose(light.sky_lux, sky.horizontal_illuminance, rtol=RELIT_OPEN_REL)


def test_canyon_floor_sky_view_factor():
    w, h, half = 8.0, 10.0, 200.0
    scene = canyon(w, h, half)
    n = 2000
    pts = np.column_stack([np.random.default_rng(2).uniform(-2, 2, n), np.zeros(n), np.zeros(n)])
    up = np.tile([0.0, 0.0, 1.0], (n, 1))
    uniform = make_sky("uniform", zenith_luminance=1.0)
    light = relit_light(scene, uniform, BASIS, visibility_of(scene, BASIS, pts, up), pts, up)
    svf = light.sky_lux.mean() / np.pi
    exact = w / np.sqrt(w * w + 4 * h * h)
    assert abs(svf / exact - 1) < RELIT_SVF_REL + canyon_end_error(w, h, half)


@pytest.fixture(scope="module")
def street():
    scene = street_scene()
    pts, nrm, _ = surface_points(scene, 1500, seed=3)
    return scene, pts, nrm, visibility_of(scene, BASIS, pts, nrm)


@pytest.mark.parametrize("sky_type,altitude,azimuth", [(1, 40.0, 180.0), (5, 40.0, 180.0), (9, 25.0, 120.0),
                                                       (12, 50.0, 200.0), (15, 20.0, 250.0)])
def test_relit_matches_direct_no_lod(street, sky_type, altitude, azimuth):
    scene, pts, nrm, vis = street
    sky = make_sky(sky_type, horizontal_illuminance=12000.0, sun=make_sun(altitude, azimuth, 60000.0))
    direct = direct_light(scene, sky, pts, nrm, elements=471, samples=8)
    relit = relit_light(scene, sky, BASIS, vis, pts, nrm)
    e = errors(relit.sky_lux, direct.sky_lux, floor=0.01 * sky.horizontal_illuminance)
    assert e["mean_rel"] < RELIT_VS_DIRECT_MEAN_REL, e
    assert abs(e["bias_rel"]) < RELIT_BIAS_REL, e
    assert lit_disagreement(relit.sun_lux, direct.sun_lux) <= SUN_LIT_DISAGREEMENT
    # the sun's light itself is the direct one's wherever both see it
    both = (relit.sun_lux > 0) & (direct.sun_lux > 0)
    assert both.any()
    np.testing.assert_allclose(relit.sun_lux[both], direct.sun_lux[both], rtol=1e-5)


def test_visibility_resumes_to_the_same_bytes(tmp_path):
    from skypoint.db import open_database
    from skypoint.light.sky_basis import COLUMN
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    db_a, _ = make_relight_db(tmp_path / "a", frames=5, per_frame=200)
    db_b, _ = make_relight_db(tmp_path / "b", frames=5, per_frame=200)
    with open_database(db_a, "w") as db:
        compute_visibility(db, database_scene(db), batch_points=1000)
    with open_database(db_b, "w") as db:
        scene = database_scene(db)
        compute_visibility(db, scene, batch_points=400, stop_after=1)
        assert len(db.chunks_with_column(COLUMN)) == 2 and db.info()["sky_visibility"]["points"] == 400
        report = compute_visibility(db, scene, batch_points=400)
        assert report.status == "resumed"
    with open_database(db_a) as a, open_database(db_b) as b:
        for (ca, _, n, _), (cb, _, _, _) in zip(a.chunks(), b.chunks()):
            va = a.read_chunk_columns(ca, n, [COLUMN])[COLUMN]
            vb = b.read_chunk_columns(cb, n, [COLUMN])[COLUMN]
            assert va.shape == (n, BASIS.bytes_per_point) and np.array_equal(va, vb)
        assert json.loads(a.meta("sky_basis"))["cells"] == BASIS.cells
        assert a.info()["sky_visibility"]["points"] == a.n_points == 1000


def test_relight_writes_a_latest_colouring_keyed_apart(tmp_path):
    from skypoint.db import open_database
    from skypoint.preprocess.colour import colouring_key
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path, frames=3, per_frame=200)
    skies = [make_sky(t, horizontal_illuminance=9000.0, sun=make_sun(35.0, 170.0, 50000.0)) for t in (12, 1)]
    with open_database(db_path, "w") as db:
        scene = database_scene(db)
        compute_visibility(db, scene)
        first = relight_database(db, skies[0], "[sky]\ntype = 12\n", scene=scene)
        second = relight_database(db, skies[1], "[sky]\ntype = 1\n", scene=scene)
        assert (first.status, second.status) == ("relit", "relit")
        assert db.colourings()[-1]["key"] == second.key
        again = relight_database(db, skies[0], "[sky]\ntype = 12\n", scene=scene)
        assert again.status == "made latest" and db.colourings()[-1]["key"] == first.key
        assert relight_database(db, skies[0], "", scene=scene).status == "already relit"
        direct = colouring_key(skies[0].fingerprint(), False, None, BASIS.cells, None)
        assert direct != first.key
        got = db.read(["sky_lux", "sun_lux", "indirect_lux", "rgb", "albedo", "elements_used"])
        want = (got["albedo"] * (got["sky_lux"][:, None] * skies[0].sky_colour
                                 + got["sun_lux"][:, None] * skies[0].sun.colour + got["indirect_lux"][:, None])
                / np.pi)
        assert (got["indirect_lux"] > 0).any()
        np.testing.assert_allclose(got["rgb"], want, rtol=1e-5, atol=1e-6)
        assert (got["elements_used"] == BASIS.cells).all() and (got["sun_lux"] > 0).any()


def test_relight_without_visibility_names_the_command(tmp_path):
    from skypoint.db import open_database
    from skypoint.errors import DatabaseError
    from skypoint.preprocess.relight import relight_database

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=50)
    sky = make_sky(1, horizontal_illuminance=9000.0)
    with open_database(db_path, "w") as db:
        with pytest.raises(DatabaseError, match="skypoint visibility"):
            relight_database(db, sky, "")
        assert db.colourings() == []


def test_python_api_relights_a_sky_file(tmp_path):
    import skypoint
    from skypoint.db import open_database
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=100)
    with open_database(db_path, "w") as db:
        compute_visibility(db, database_scene(db))
    sky = tmp_path / "sky.toml"
    sky.write_text("[sky]\ntype = 12\nhorizontal_illuminance = 10000.0\n\n[sun]\naltitude = 40.0\nazimuth = 180.0\n"
                   "direct_normal_illuminance = 60000.0\n")
    report = skypoint.relight(db_path, sky)
    assert report.status == "relit" and report.points == 200
    with open_database(db_path) as db:
        assert db.colourings()[-1]["key"] == report.key and db.sky().type == 12


def test_relight_interrupted_leaves_the_previous_colouring_and_resumes(tmp_path):
    from skypoint.db import open_database
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path, frames=4, per_frame=100)
    skies = [make_sky(t, horizontal_illuminance=9000.0, sun=make_sun(35.0, 170.0, 50000.0)) for t in (1, 12)]
    texts = [f"[sky]\ntype = {t}\nhorizontal_illuminance = 9000.0\n\n[sun]\naltitude = 35.0\nazimuth = 170.0\n"
             "direct_normal_illuminance = 50000.0\n" for t in (1, 12)]

    def stop_after_a_batch(done: int, total: int) -> None:
        if done >= 100:
            raise KeyboardInterrupt

    with open_database(db_path, "w") as db:
        scene = database_scene(db)
        compute_visibility(db, scene)
        first = relight_database(db, skies[0], texts[0], scene=scene)
        with pytest.raises(KeyboardInterrupt):
            relight_database(db, skies[1], texts[1], scene=scene, batch_points=100,
                             progress=stop_after_a_batch)
        partial = db.colourings()[-1]
        assert partial["completed"] is None and partial["points_coloured"] == 100
        assert db.sky().type == 1                   # readers keep the complete one
        whole = db.read(["sky_lux"], colouring=first.key)["sky_lux"]
        assert len(whole) == 400
        again = relight_database(db, skies[1], texts[1], scene=scene, batch_points=100)
        assert again.status == "resumed" and db.colourings()[-1]["key"] == again.key and db.sky().type == 12
        assert db.colourings()[-1]["points_coloured"] == 400
