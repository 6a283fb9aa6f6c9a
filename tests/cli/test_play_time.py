"""`play --time`: the relight provider's colours for every chunk against
`skypoint relight` at the same instant, the benchmark relit at a time, and
bad input (a time without zone, a database without visibility) as one
line and a non-zero exit."""
from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from helpers import skypoint
from helpers.relight import TIMED_SKY, make_relight_db, one_error_line
from tolerances import PLAY_RELIGHT_RTOL



@pytest.fixture(scope="module")
def street(tmp_path_factory) -> tuple[Path, Path]:
    """(database with visibility and a relit colouring at 09:30, its sky file)."""
    folder = tmp_path_factory.mktemp("playtime")
    db, _ = make_relight_db(folder, frames=3, per_frame=300)
    r = skypoint("visibility", str(db), "--quiet")
    assert r.returncode == 0, r.stderr
    sky = folder / "sky.toml"
    sky.write_text(TIMED_SKY.format(time="2026-03-21T09:30:00+01:00"))
    # the live provider relights the direct sky and sun (no interreflection): compare with the same
    r = skypoint("relight", str(db), "--sky", str(sky), "--bounces", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    return db, sky


def test_the_provider_relights_every_chunk_as_skypoint_relight(street):
    from skypoint.db import open_database
    from skypoint.preprocess.visibility import database_scene, require_visibility
    from skypoint.render.play_time import play_clock

    db_path, sky = street
    # the clock starts at 09:15 and steps to the relit colouring's 09:30
    when = dt.datetime(2026, 3, 21, 9, 15, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    clock, colours = play_clock(db_path, when, str(sky), None, require_visibility, database_scene)
    v0 = colours.version
    clock.step(15)
    assert colours.version == v0 + 1 and clock.when.hour == 9 and clock.when.minute == 30
    with open_database(db_path, mode="r") as db:
        relit = db.colouring_id(None)
        lit_any = 0
        for cid, _, n, _ in db.chunks():
            rgb, lux = colours.colours(db, cid, n)
            want = db.read_chunk_light(relit, cid, n)
            np.testing.assert_allclose(rgb, want["rgb"], rtol=PLAY_RELIGHT_RTOL, atol=1e-6 * float(want["rgb"].max()))
            np.testing.assert_allclose(lux, want["sky_lux"] + want["sun_lux"], rtol=PLAY_RELIGHT_RTOL,
                                       atol=1e-3)
            lit_any += int((want["sun_lux"] > 0).sum())
    assert lit_any > 0  # the sun reaches some points at that hour: the shadow rays were compared too


def test_the_clock_reports_time_and_sun_and_moves_them(street):
    from skypoint.preprocess.visibility import database_scene, require_visibility
    from skypoint.render.play_time import play_clock

    db_path, sky = street
    when = dt.datetime(2026, 3, 21, 12, 0, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    clock, _ = play_clock(db_path, when, str(sky), None, require_visibility, database_scene)
    hud0, state0 = clock.hud(), clock.state()
    assert hud0.startswith("2026-03-21 12:00 +01:00") and "time=2026-03-21T12:00+01:00" in state0
    alt0, az0 = clock.sun_angles()
    clock.step_days(-1)
    assert clock.hud().startswith("2026-03-20 12:00 +01:00")
    clock.step(-180)  # 09:00: lower and further east
    alt1, az1 = clock.sun_angles()
    assert alt1 < alt0 and az1 < az0
    clock.toggle_cycle()
    assert not clock.advance(0.1) and clock.advance(10.0) and clock.when.hour > 9


@pytest.mark.gl
def test_play_benchmark_at_a_time(street):
    import json

    db, sky = street
    r = skypoint("play", str(db), "--benchmark", "--time", "2026-03-21T10:00+01:00", "--sky", str(sky))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["frames"] > 0


def test_play_time_without_zone_is_one_line(street):
    db, sky = street
    line = one_error_line(skypoint("play", str(db), "--time", "2026-03-21T09:00", "--sky", str(sky)))
    assert "--time" in line and "zone" in line


def test_play_time_without_visibility_names_the_command(tmp_path):
    db, _ = make_relight_db(tmp_path, frames=1, per_frame=50)
    sky = tmp_path / "sky.toml"
    sky.write_text(TIMED_SKY.format(time="2026-03-21T09:30:00+01:00"))
    line = one_error_line(skypoint("play", str(db), "--time", "2026-03-21T09:00+01:00", "--sky", str(sky)))
    assert str(db) in line and "skypoint visibility DB" in line
