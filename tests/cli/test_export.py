"""`skypoint export` end to end on a real database made by `skypoint
preprocess` of a tiny townscape, against the still renderer; writers and bad input."""
from __future__ import annotations

import shutil
import sqlite3
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tolerances import EXPORT_HOLE_FRACTION_TOL, EXPORT_LATER_FRAME_REGRESSION_8BIT, EXPORT_MEAN_ABS_TOL_8BIT

from helpers import make_tiny_db, skypoint
from tolerances import F32_REL, VIDEO_RATE_REL

FRAMES = 6


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory) -> Path:
    return make_tiny_db(tmp_path_factory.mktemp("tiny"))


def _one_error_line(r: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("skypoint: error:")]
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.gl
def test_mp4_decodes_with_the_paths_frames_size_and_fps(tiny_db, tmp_path):
    import av

    out = tmp_path / "fly.mp4"
    r = skypoint("export", str(tiny_db), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    with av.open(str(out)) as c:
        stream = c.streams.video[0]
        frames = list(c.decode(video=0))
        assert (stream.width, stream.height) == (160, 96)
        assert float(stream.average_rate) == pytest.approx(24.0, rel=VIDEO_RATE_REL)
    assert len(frames) == FRAMES
    assert [p.name for p in tmp_path.iterdir()] == ["fly.mp4"]  # no temporary left


@pytest.mark.gl
def test_png_frames_match_the_still_render_and_have_no_holes(tiny_db, tmp_path):
    """Exported frames against `skypoint render` of the same frames (the whole
    pipeline: the database's colouring and the point renderer)."""
    from PIL import Image

    from skypoint.db import open_database
    from skypoint.render.export import open_source
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.render.still import render_frame
    from skypoint.points.tonemap import exposure_for_sky, to_8bit
    from skypoint.scene import load_scene
    from skypoint.gl.context import shared_context

    r = skypoint("export", str(tiny_db), "--out", str(tmp_path / "png"), "--format", "png", "--frames", "0:6", "--quiet")
    assert r.returncode == 0, r.stderr
    src = open_source(tiny_db)
    scene = load_scene([tiny_db.parent / "scene.obj"])
    k = exposure_for_sky(src.sky)
    renderer = make_point_renderer(shared_context(), src.cloud, src.path.resolution, sky_map(src.sky))
    diffs, holes = [], []
    for f in (0, 3, 5):
        png = np.asarray(Image.open(tmp_path / "png" / f"frame_{f:05d}.png")).astype(float)
        still = render_frame(scene, src.sky, src.path, f, elements=32)
        diffs.append(np.abs(png - to_8bit(still.linear, k)).mean())
        cover = renderer.render(View.from_path(src.path, f), k).coverage
        holes.append((np.isfinite(still.lux) & (cover == 0)).mean())
    renderer.release()
    with open_database(tiny_db) as db:
        assert db.frames_done == FRAMES
        # both sides hold the default bounce of reflected light (from the same patches)
        assert db.read(["indirect_lux"])["indirect_lux"].max() > 0
    assert max(holes) <= EXPORT_HOLE_FRACTION_TOL, holes
    # frame 0 draws only the points it acquired: the target holds
    # (measured 0.8-1.0)
    assert diffs[0] <= EXPORT_MEAN_ABS_TOL_8BIT, diffs
    # later frames also draw points acquired up to 100 m back at 160x96,
    # whose one colour each now spans a pixel or more of the nearer view
    # (EXPORT_LATER_FRAME_REGRESSION_8BIT)
    assert max(diffs[1:]) <= EXPORT_LATER_FRAME_REGRESSION_8BIT, diffs


@pytest.mark.gl
def test_exr_holds_linear_rgb_and_lux(tiny_db, tmp_path):
    from skypoint.render.export import open_source
    from skypoint.render.frames_io import read_exr
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.points.tonemap import exposure_for_sky
    from skypoint.gl.context import shared_context

    r = skypoint("export", str(tiny_db), "--out", str(tmp_path / "exr"), "--format", "exr", "--frames", "2:4", "--quiet")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "exr").iterdir()) == ["frame_00002.exr", "frame_00003.exr"]
    ch = read_exr(tmp_path / "exr" / "frame_00002.exr")
    assert set(ch) == {"R", "G", "B", "lux"}
    src = open_source(tiny_db)
    frame = make_point_renderer(shared_context(), src.cloud, src.path.resolution, sky_map(src.sky)).render(
        View.from_path(src.path, 2), exposure_for_sky(src.sky))
    np.testing.assert_allclose(np.stack([ch["R"], ch["G"], ch["B"]], -1), frame.linear, rtol=F32_REL)
    # lux: where a point is drawn, the averaged stored lux (sun + sky), > 0 in daylight
    covered = frame.coverage > 0
    assert np.all(ch["lux"][~covered] == 0) and np.median(ch["lux"][covered]) > 1000.0


def test_frames_spec_parsing():
    from skypoint.errors import InputError
    from skypoint.render.export import parse_frames

    assert parse_frames("2:5", 10) == range(2, 5)
    assert parse_frames(":3", 10) == range(0, 3) and parse_frames("7:", 10) == range(7, 10)
    assert parse_frames("4", 10) == range(4, 5)
    for bad in ("5:2", "0:11", "a:b", "-1:3"):
        with pytest.raises(InputError):
            parse_frames(bad, 10)


def test_odd_sizes_are_padded_for_yuv420p():
    from skypoint.render.frames_io import even_pad

    img = np.arange(3 * 5 * 3, dtype=np.uint8).reshape(3, 5, 3)
    out = even_pad(img)
    assert out.shape == (4, 6, 3)
    assert np.array_equal(out[:3, :5], img) and np.array_equal(out[3, :5], img[2]) and np.array_equal(out[:3, 5], img[:, 4])


# --- bad input ------------------------------------------------------------------

def test_unknown_format_is_one_line_and_writes_nothing(tiny_db, tmp_path):
    line = _one_error_line(skypoint("export", str(tiny_db), "--out", str(tmp_path / "x"), "--format", "gif"))
    assert "unknown format 'gif'" in line and "mp4, png, exr" in line
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("command", ["export", "play"])
def test_an_unknown_point_method_is_click_s_usage_line_and_writes_nothing(tiny_db, tmp_path, command):
    """A --method outside defaults.POINTS.methods: click's usage error (its
    one Error line naming the option and the choices), exit 2, no output."""
    args = ["--out", str(tmp_path / "x.mp4")] if command == "export" else ["--benchmark"]
    r = skypoint(command, str(tiny_db), *args, "--method", "splats")
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("Error:")]
    assert r.returncode == 2 and len(errors) == 1, r.stderr
    assert "'--method'" in errors[0] and "'splats'" in errors[0] and "'auto', 'compute', 'cpu', 'points'" in errors[0]
    assert not r.stdout and not (tmp_path / "x.mp4").exists()


@pytest.mark.gl
def test_unwritable_output_is_one_line_and_leaves_nothing(tiny_db, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    line = _one_error_line(skypoint("export", str(tiny_db), "--out", str(blocker / "fly.mp4"), "--quiet"))
    assert str(blocker / "fly.mp4") in line and "cannot write" in line
    line = _one_error_line(skypoint("export", str(tiny_db), "--out", str(blocker / "frames"), "--format", "png"))
    assert "cannot write" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_missing_database_is_one_line(tmp_path):
    line = _one_error_line(skypoint("export", str(tmp_path / "none.db"), "--out", str(tmp_path / "a.mp4")))
    assert "none.db" in line


@pytest.mark.gl
def test_database_without_colours_is_one_line(tmp_path):
    db = make_tiny_db(tmp_path / "grey", sky=False)
    line = _one_error_line(skypoint("export", str(db), "--out", str(tmp_path / "a.mp4")))
    assert str(db) in line and "colour" in line
    assert not (tmp_path / "a.mp4").exists()


@pytest.mark.gl
def test_empty_database_is_one_line(tmp_path):
    from skypoint.camera.path import make_path

    up = make_path([[0, -500, 10], [0, -501, 10]], [[0, -500, 100], [0, -501, 100]], resolution=(32, 24))
    db = make_tiny_db(tmp_path / "empty", path_override=up)  # looks straight up: nothing acquired
    line = _one_error_line(skypoint("export", str(db), "--out", str(tmp_path / "a.mp4")))
    assert str(db) in line and "no points" in line


@pytest.mark.gl
def test_database_still_being_written_exports_what_is_committed(tiny_db, tmp_path):
    """Drop the last three frames' rows, as if preprocess were still at frame 3."""
    db = tmp_path / "part.db"
    shutil.copy(tiny_db, db)
    with sqlite3.connect(db) as con:
        ids = [r[0] for r in con.execute("SELECT id FROM chunks WHERE frame >= 3")]
        for table, col in (("colour_columns", "chunk"), ("chunk_columns", "chunk"), ("chunks", "id")):
            con.executemany(f"DELETE FROM {table} WHERE {col} = ?", [(i,) for i in ids])
        con.execute("DELETE FROM frames WHERE frame >= 3")
    r = skypoint("export", str(db), "--out", str(tmp_path / "p.mp4"), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "still being written (3 of 6 frames committed)" in r.stderr
    import av

    with av.open(str(tmp_path / "p.mp4")) as c:
        assert len(list(c.decode(video=0))) == FRAMES


@pytest.mark.gl
def test_a_tighter_splat_reach_brings_later_frames_nearer_the_still(tiny_db, tmp_path):
    """--max-splat-px 2: the surfels of points acquired far back no longer
    overhang silhouettes and smear shadow edges by up to 8 px, at the cost of
    more points; later frames come nearer the direct render (measured
    6.1 / 4.5 -> 5.1 / 3.6 at 160x96, 45k -> 54k points; 6.0-9.1 -> 4.8-5.3
    before the surfels' elongation was capped), with no more holes."""
    from skypoint.render.export import open_source
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.render.still import render_frame
    from skypoint.points.tonemap import exposure_for_sky, to_8bit
    from skypoint.scene import load_scene
    from skypoint.gl.context import shared_context

    tight = make_tiny_db(tmp_path, extra=("--max-splat-px", "2"))
    scene = load_scene([tight.parent / "scene.obj"])
    errors = {}
    for name, db in (("default", tiny_db), ("tight", tight)):
        src = open_source(db)
        k = exposure_for_sky(src.sky)
        renderer = make_point_renderer(shared_context(), src.cloud, src.path.resolution, sky_map(src.sky))
        errors[name] = []
        for f in (3, 5):
            view = View.from_path(src.path, f)
            still = render_frame(scene, src.sky, src.path, f, elements=32)
            errors[name].append(np.abs(renderer.render_srgb(view, k).astype(float) - to_8bit(still.linear, k)).mean())
            holes = (np.isfinite(still.lux) & (renderer.render(view, k).coverage == 0)).mean()
            assert holes <= EXPORT_HOLE_FRACTION_TOL, (name, f, holes)
        renderer.release()
        errors[name + " points"] = src.cloud.n_points
    assert errors["tight points"] > errors["default points"]
    for d, t in zip(errors["default"], errors["tight"]):
        assert t <= 0.9 * d, errors
