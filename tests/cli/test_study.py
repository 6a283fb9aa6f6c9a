"""`skypoint export --times`: the shadow study on a tiny relightable townscape.
Its frame count, a frame against `export` of the database relit with that
instant's sky, a shadow that moves from morning to afternoon, the clock in
the corner, and bad input as one line, a non-zero exit and no output."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint
from helpers.relight import TIMED_SKY, make_relight_db, one_error_line
from tolerances import STUDY_SHADOW_LEVELS, STUDY_SHADOW_SHARE, STUDY_VS_RELIT_EXPORT_MAX_8BIT

DAY = "2026-03-21T09:00+01:00/15:00"


def _png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), np.int16)


@pytest.fixture(scope="module")
def study_db(tmp_path_factory) -> Path:
    db = make_tiny_db(tmp_path_factory.mktemp("study"), extra=("--relightable",))
    (db.parent / "study.toml").write_text(TIMED_SKY.format(time="2026-03-21T12:00:00+01:00"))
    return db


@pytest.fixture(scope="module")
def study_pngs(study_db) -> Path:
    """09:00, 12:00 and 15:00 at frame 2, no clock."""
    out = study_db.parent / "study_png"
    r = skypoint("export", str(study_db), "--times", DAY, "--step", "3h", "--frame", "2", "--sky",
                 str(study_db.parent / "study.toml"), "--format", "png", "--no-clock", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "wrote 3 frames" in r.stderr and "left" not in r.stderr  # one frame: nothing zipped, nothing left out
    return out


@pytest.mark.gl
def test_a_study_at_one_frame_has_a_frame_per_instant(study_pngs):
    assert sorted(p.name for p in study_pngs.iterdir()) == [f"frame_{k:05d}.png" for k in range(3)]


@pytest.mark.gl
def test_a_study_frame_equals_export_of_the_database_relit_at_that_instant(study_db, study_pngs, tmp_path):
    relit = tmp_path / "relit.db"
    shutil.copy(study_db, relit)
    sky = tmp_path / "noon.toml"
    sky.write_text(TIMED_SKY.format(time="2026-03-21T12:00:00+01:00"))
    # the study draws the direct light only, so the relight it is compared with does too
    r = skypoint("relight", str(relit), "--sky", str(sky), "--bounces", "0", "--quiet")
    assert r.returncode == 0, r.stderr
    r = skypoint("export", str(relit), "--frames", "2", "--format", "png", "--out", str(tmp_path / "png"), "--quiet")
    assert r.returncode == 0, r.stderr
    # 12:00 is the brightest instant of the three (solar noon is ~12:43 there), so its exposure is the study's
    study = _png(sorted(study_pngs.iterdir())[1])
    export = _png(next((tmp_path / "png").iterdir()))
    assert study.shape == export.shape
    assert np.abs(study - export).max() <= STUDY_VS_RELIT_EXPORT_MAX_8BIT
    assert study.std() > 5  # a real picture, not two blank frames


@pytest.mark.gl
def test_the_shadows_move_between_morning_and_afternoon(study_pngs):
    frames = sorted(study_pngs.iterdir())
    diff = _png(frames[2]).mean(axis=2) - _png(frames[0]).mean(axis=2)
    assert (diff > STUDY_SHADOW_LEVELS).mean() > STUDY_SHADOW_SHARE
    assert (diff < -STUDY_SHADOW_LEVELS).mean() > STUDY_SHADOW_SHARE


@pytest.mark.gl
def test_zipped_with_the_path_the_shorter_sets_the_length_and_the_clock_is_drawn(study_db, study_pngs, tmp_path):
    import av

    out = tmp_path / "study.mp4"
    r = skypoint("export", str(study_db), "--times", DAY, "--step", "2h", "--sky", str(study_db.parent / "study.toml"),
                 "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "6 path frames and 4 instants: the study draws the first 4" in r.stderr
    with av.open(str(out)) as c:
        assert len(list(c.decode(video=0))) == 4
    # the clock: the same instant at frame 2 with and without it differs only in the top-left corner
    png = tmp_path / "clock"
    r = skypoint("export", str(study_db), "--times", DAY, "--step", "3h", "--frame", "2", "--sky",
                 str(study_db.parent / "study.toml"), "--format", "png", "--out", str(png), "--quiet")
    assert r.returncode == 0, r.stderr
    with_clock, without = _png(sorted(png.iterdir())[0]), _png(sorted(study_pngs.iterdir())[0])
    changed = np.argwhere(np.any(with_clock != without, axis=2))
    assert len(changed) > 50
    h, w = without.shape[:2]
    assert changed[:, 0].max() < h / 2 and changed[:, 1].min() < w / 4


def test_plan_pairs_frames_and_instants():
    from skypoint.render.study import plan_study

    one = plan_study(6, 3, 2)
    assert one.pairs == ((2, 0), (2, 1), (2, 2)) and one.note() is None
    zipped = plan_study(6, 4, None)
    assert zipped.pairs == ((0, 0), (1, 1), (2, 2), (3, 3)) and "leaves the other path frames out" in zipped.note()
    assert plan_study(3, 5, None, range(1, 3)).pairs == ((1, 0), (2, 1))


def test_clock_text_is_local_time_with_zone_and_the_sun():
    import datetime as dt

    from skypoint.render.study import clock_text, study_instants
    from skypoint.sky import make_sky, make_sun

    times = study_instants("2026-03-21T09:00+01:00/10:00", "15min")
    assert len(times) == 5 and times[1] == dt.datetime(2026, 3, 21, 8, 15, tzinfo=dt.timezone.utc)
    sky = make_sky(1, horizontal_illuminance=10000.0, sun=make_sun(20.0, 135.0, 50000.0))
    assert clock_text(times[1], sky) == "2026-03-21 09:15 +01:00\nsun 20.0 deg up, azimuth 135.0 deg"


@pytest.mark.parametrize("args, words", [
    (("--times", "2026-03-21T09:00/15:00"), "has no time zone"),
    (("--times", DAY, "--step", "0min"), "is zero"),
    (("--times", "2026-03-21T15:00+01:00/09:00"), "ends before it starts"),
    (("--times", DAY, "--frame", "99"), "--frame 99 is outside the path's frames 0 to 5"),
    (("--times", DAY), "no sky visibility; run `skypoint visibility DB`"),
    (("--frame", "1"), "--frame goes with --times"),
])
def test_bad_study_input_is_one_line_and_writes_nothing(tmp_path, args, words):
    db, _ = make_relight_db(tmp_path)
    sky = tmp_path / "sky.toml"
    sky.write_text(TIMED_SKY.format(time="2026-03-21T12:00:00+01:00"))
    out = tmp_path / "study.mp4"
    line = one_error_line(skypoint("export", str(db), *args, "--sky", str(sky), "--out", str(out), "--quiet"))
    assert words in line, line
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith("study")]
