"""`skypoint sunhours` and `export --by sunhours` on a tiny preprocessed
townscape: the points' order, the hours against a plain ray a minute, the
output formats, and bad input as one line with a non-zero exit."""
from __future__ import annotations

import datetime as dt
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint
from tolerances import F32_REL, SUNHOURS_MEDIAN_VS_PLAIN_MIN

PLACE = ("--latitude", "52.08", "--longitude", "4.31", "--tz", "+01:00")


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory) -> Path:
    """The tiny townscape, acquired and never coloured: sunlight hours need no sky."""
    return make_tiny_db(tmp_path_factory.mktemp("sunhours"), sky=False)


@pytest.fixture(scope="module")
def hours_npz(tiny_db) -> Path:
    out = tiny_db.parent / "hours.npz"
    r = skypoint("sunhours", str(tiny_db), "--date", "2026-03-21", *PLACE, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "time zone +01:00" in r.stdout and "sun above 0 deg for 12.1" in r.stdout
    return out


def _one_error_line(r: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("skypoint: error:")]
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.gl
def test_hours_come_in_points_order_and_match_a_plain_ray_a_minute(tiny_db, hours_npz, tmp_path):
    from skypoint.db import open_database
    from skypoint.light.rays import ray_caster
    from skypoint.light.sunhours import plain_sunlight_hours, sun_path
    from skypoint.preprocess.sunhours_db import database_scene

    pts = tmp_path / "points.npz"
    assert skypoint("points", str(tiny_db), "--out", str(pts)).returncode == 0
    with np.load(hours_npz) as h, np.load(pts) as p:
        assert sorted(h.files) == ["hours", "position"] and h["position"].dtype == np.float64
        np.testing.assert_array_equal(h["position"], p["position"])
        hours, normal = h["hours"], p["normal"]
    tz = dt.timezone(dt.timedelta(hours=1))
    path = sun_path(dt.datetime(2026, 3, 21, tzinfo=tz), dt.datetime(2026, 3, 22, tzinfo=tz),
                    dt.timedelta(minutes=1), 52.08, 4.31)
    assert hours.min() >= 0.0 and hours.max() <= path.day_hours * (1 + F32_REL)
    assert (hours == 0).mean() < 0.9 and (hours > 0).mean() > 0.1
    with open_database(tiny_db) as db:
        scene = database_scene(db)            # from the database's own record of its scene files
        origin = np.asarray(db.origin)
    some = np.random.default_rng(0).choice(len(hours), 2000, replace=False)
    with np.load(hours_npz) as h:
        local = h["position"][some] - origin
    plain = plain_sunlight_hours(ray_caster(scene), local, normal[some], path)
    assert np.median(np.abs(plain - hours[some])) * 60 <= SUNHOURS_MEDIAN_VS_PLAIN_MIN


@pytest.mark.gl
def test_ply_and_las_carry_the_hours(tiny_db, hours_npz, tmp_path):
    import laspy

    with np.load(hours_npz) as h:
        hours = h["hours"]
    las = tmp_path / "h.las"
    r = skypoint("sunhours", str(tiny_db), "--date", "2026-03-21", *PLACE, "--out", str(las))
    assert r.returncode == 0, r.stderr
    with laspy.open(las) as f:
        got = f.read()
    np.testing.assert_array_equal(np.asarray(got["hours"]), hours)
    ply = tmp_path / "h.ply"
    r = skypoint("sunhours", str(tiny_db), "--date", "2026-03-21", *PLACE, "--out", str(ply))
    assert r.returncode == 0, r.stderr
    head = ply.read_bytes()[:2000]
    assert b"property float hours\n" in head and f"element vertex {len(hours)}\n".encode() in head


@pytest.mark.gl
def test_a_shorter_window_and_a_higher_sun_give_fewer_hours(tiny_db, hours_npz, tmp_path):
    out = tmp_path / "noon.npz"
    r = skypoint("sunhours", str(tiny_db), "--date", "2026-03-21", "--from", "09:00", "--to", "15:00",
                 "--min-altitude", "20", "--step", "5min", *PLACE, "--out", str(out))
    assert r.returncode == 0, r.stderr
    with np.load(out) as a, np.load(hours_npz) as b:
        assert a["hours"].max() <= 6.0 + F32_REL
        # within a step of the whole day's count, but for the few points whose short shadows one grid sees
        # and the other misses
        assert (a["hours"] > b["hours"] + 5 / 60).mean() < 0.01


@pytest.mark.gl
@pytest.mark.parametrize("args,expect", [
    (("--date", "2026-03-21", "--step", "0min", *PLACE), "zero"),
    (("--date", "2026-03-21", "--from", "15:00", "--to", "09:00", *PLACE), "not after"),
    (("--date", "2026-03-21", "--latitude", "52", "--longitude", "4", "--tz", "Atlantis/Capital"), "neither"),
    (("--date", "2026-03-21"), "no CRS"),
    (("--date", "21/03/2026", *PLACE), "not a date"),
    (("--date", "2026-03-21", "--step", "7min", *PLACE), "not a whole number of 7min steps"),
])
def test_bad_input_is_one_line_and_writes_nothing(tiny_db, tmp_path, args, expect):
    out = tmp_path / "x.npz"
    r = skypoint("sunhours", str(tiny_db), *args, "--out", str(out))
    assert expect in _one_error_line(r)
    assert not out.exists()


@pytest.mark.gl
def test_another_scene_or_no_points_is_refused(tiny_db, tmp_path):
    from skypoint.db import open_database
    from skypoint.samples.boxes import boxes_sample
    from skypoint.samples.writer import write_sample

    other = write_sample(boxes_sample(300, seed=2), tmp_path / "boxes")["scene"]
    r = skypoint("sunhours", str(tiny_db), str(other), "--date", "2026-03-21", *PLACE, "--out",
                 str(tmp_path / "x.npz"))
    assert "not the scene this database was made from" in _one_error_line(r)
    empty = tmp_path / "empty.db"
    open_database(empty, "w").close()
    r = skypoint("sunhours", str(empty), "--date", "2026-03-21", *PLACE, "--out", str(tmp_path / "y.npz"))
    assert "has no points" in _one_error_line(r)
    assert not (tmp_path / "x.npz").exists() and not (tmp_path / "y.npz").exists()


@pytest.mark.gl
def test_export_by_sunhours_draws_the_palette_and_a_legend(tiny_db, hours_npz, tmp_path):
    from PIL import Image

    from skypoint.render.falsecolour import LEGEND_WIDTH, palette

    out = tmp_path / "frames"
    r = skypoint("export", str(tiny_db), "--by", "sunhours", "--hours", str(hours_npz), "--scale", "12",
                 "--format", "png", "--frames", "2:4", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    frames = sorted(out.glob("*.png"))
    assert len(frames) == 2
    img = np.asarray(Image.open(frames[0]).convert("RGB")).astype(np.int64)
    scene = img[:, :-LEGEND_WIDTH].reshape(-1, 3)
    lit = scene[scene.sum(axis=1) > 0]
    assert len(lit) > 0.3 * len(scene)
    # every drawn pixel is near the palette (splats blend neighbours of similar hours)
    ramp = np.round(palette(np.linspace(0, 1, 256)) * 255)
    nearest = np.abs(lit[:, None, :] - ramp[None]).sum(axis=2).min(axis=1)
    assert np.median(nearest) <= 6
    legend = img[:, -LEGEND_WIDTH:]
    assert (legend.sum(axis=2) > 0).mean() > 0.1      # the scale bar's blocks and labels


@pytest.mark.gl
def test_export_by_sunhours_needs_this_databases_hours(tiny_db, hours_npz, tmp_path):
    r = skypoint("export", str(tiny_db), "--by", "sunhours", "--out", str(tmp_path / "a.mp4"))
    assert "--hours" in _one_error_line(r)
    bad = tmp_path / "bad.npz"
    with np.load(hours_npz) as h:
        np.savez(bad, hours=h["hours"][:-1], position=h["position"][:-1])
    r = skypoint("export", str(tiny_db), "--by", "sunhours", "--hours", str(bad), "--out", str(tmp_path / "b.mp4"))
    assert "run skypoint sunhours on this database again" in _one_error_line(r)
    assert not (tmp_path / "a.mp4").exists() and not (tmp_path / "b.mp4").exists()
