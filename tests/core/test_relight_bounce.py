"""Relighting the interreflection (skypoint/preprocess/bounce_store.py,
skypoint/light/bounce_relight.py): a relit colouring's indirect_lux against
a direct colouring's with the same bounces and sky, for an overcast sky
and a sun at two times of day with one bounce, a sun with two, and the
refusal of bounces the stored gathers were not made for."""
from __future__ import annotations

import numpy as np
import pytest

from helpers.relight import make_relight_db
from tolerances import RELIT_BOUNCE_MEAN_REL, RELIT_BOUNCE_P95_REL

from skypoint.sky import make_sky
from skypoint.sky.model import make_sun

SKIES = {"overcast": make_sky(1, horizontal_illuminance=8000.0),
         "low morning sun": make_sky(12, horizontal_illuminance=12000.0, sun=make_sun(15.0, 100.0, 60000.0)),
         "high afternoon sun": make_sky(12, horizontal_illuminance=12000.0, sun=make_sun(55.0, 230.0, 60000.0))}


@pytest.fixture(scope="module")
def street_db(tmp_path_factory):
    from skypoint.db import open_database
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path_factory.mktemp("bounce"), frames=3, per_frame=400)
    with open_database(db_path, "w") as db:
        report = compute_visibility(db, database_scene(db), bounces=1)
    assert report.bounces == 1
    return db_path


@pytest.mark.parametrize("name", ["overcast", "low morning sun", "high afternoon sun"])
def test_relit_indirect_matches_a_direct_colouring(street_db, name):
    from skypoint.db import open_database
    from skypoint.preprocess.colour import colour_database
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import database_scene

    sky = SKIES[name]
    with open_database(street_db, "w") as db:
        scene = database_scene(db)
        direct = colour_database(db, scene, sky, "", lod=False, bounces=1)
        relit = relight_database(db, sky, "", scene=scene, bounces=1)
        assert relit.bounces == 1 and relit.key != direct.key
        assert "1 bounce" in db.colourings()[-1]["backend"]
        want = db.read(["indirect_lux"], colouring=direct.key)["indirect_lux"].astype(np.float64)
        got = db.read(["indirect_lux", "sky_lux", "sun_lux", "rgb", "albedo"], colouring=relit.key)
    e = got["indirect_lux"].astype(np.float64)
    assert want.mean() > 0.02 * sky.horizontal_illuminance       # a street: the bounce is there to compare
    assert np.abs(e - want).mean() / want.mean() < RELIT_BOUNCE_MEAN_REL
    assert np.percentile(np.abs(e - want) / np.maximum(want, 1e-3 * want.mean()), 95) < RELIT_BOUNCE_P95_REL
    sun = np.zeros(3) if sky.sun is None else sky.sun.colour
    rgb = got["albedo"] * (got["sky_lux"][:, None] * sky.sky_colour + got["sun_lux"][:, None] * sun
                           + e[:, None]) / np.pi
    np.testing.assert_allclose(got["rgb"], rgb, rtol=1e-4, atol=1e-5)


def test_relight_without_bounces_writes_no_indirect_light(street_db):
    from skypoint.db import open_database
    from skypoint.preprocess.relight import relight_database

    sky = SKIES["low morning sun"]
    with open_database(street_db, "w") as db:
        with_bounce = relight_database(db, sky, "", bounces=1)
        without = relight_database(db, sky, "", bounces=0)
        assert without.key != with_bounce.key and without.bounces == 0
        assert (db.read(["indirect_lux"], colouring=without.key)["indirect_lux"] == 0).all()
        assert (db.read(["indirect_lux"], colouring=with_bounce.key)["indirect_lux"] > 0).mean() > 0.9


def test_relight_refuses_bounces_the_gathers_were_not_made_for(street_db):
    from skypoint.db import open_database
    from skypoint.errors import DatabaseError
    from skypoint.preprocess.relight import relight_database

    with open_database(street_db, "w") as db:
        n = len(db.colourings())
        with pytest.raises(DatabaseError, match=r"2 bounces.*gathers for 1.*--bounces 2"):
            relight_database(db, SKIES["overcast"], "", bounces=2)
        assert len(db.colourings()) == n                              # nothing begun


def test_two_relit_bounces_match_a_direct_colouring(tmp_path):
    from skypoint.db import open_database
    from skypoint.preprocess.colour import colour_database
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=300, seed=1)
    sky = SKIES["high afternoon sun"]
    with open_database(db_path, "w") as db:
        scene = database_scene(db)
        assert compute_visibility(db, scene, cells=288, bounces=2).bounces == 2
        one = relight_database(db, sky, "", scene=scene, bounces=1)
        two = relight_database(db, sky, "", scene=scene, bounces=2)
        direct = colour_database(db, scene, sky, "", lod=False, bounces=2)
        want = db.read(["indirect_lux"], colouring=direct.key)["indirect_lux"].astype(np.float64)
        got = db.read(["indirect_lux"], colouring=two.key)["indirect_lux"].astype(np.float64)
        first = db.read(["indirect_lux"], colouring=one.key)["indirect_lux"].astype(np.float64)
    assert np.abs(got - want).mean() / want.mean() < RELIT_BOUNCE_MEAN_REL
    assert np.percentile(np.abs(got - want) / np.maximum(want, 1e-3 * want.mean()), 95) < RELIT_BOUNCE_P95_REL
    assert (got >= first - 1e-3).all() and got.mean() > first.mean()   # a second bounce only adds light
