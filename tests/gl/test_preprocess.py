"""`preprocess` end to end: resume after SIGKILL gives identical points,
recolouring keeps the points, a database of another scene or path is refused,
and the real illuminance engine colours a small database."""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skypoint.db import open_database
from skypoint.preprocess import preprocess
from skypoint.light.result import Illuminance
from skypoint.samples.writer import write_sample

from tolerances import F32_CHAIN_REL, F32_LUX_ABS, F32_REL

pytestmark = pytest.mark.gl

POINT_FIELDS = ["position", "normal", "albedo", "triangle", "frame", "nearest_distance", "footprint"]


def _sample_dir(sample, folder: Path, resolution) -> Path:
    sample = dataclasses.replace(sample, path=dataclasses.replace(sample.path, resolution=resolution))
    write_sample(sample, folder)
    return folder


def _run(argv, capsys):
    from skypoint.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


def test_kill_and_resume_is_identical(small_boxes, tmp_path):
    d = _sample_dir(small_boxes, tmp_path / "s", (320, 320))
    args = [sys.executable, "-m", "skypoint", "preprocess", str(d / "scene.obj"), "--path", str(d / "path.json"),
            "--quiet"]
    db = tmp_path / "killed.db"
    proc = subprocess.Popen(args + ["--db", str(db)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    killed_at = None
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if db.exists():
            try:
                with open_database(db) as r:
                    done = r.frames_done
            except Exception:
                done = 0
            if done >= 3:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                killed_at = done
                break
        time.sleep(0.01)
    assert killed_at is not None and killed_at < 30, "the run finished before it could be killed"
    subprocess.run(args + ["--db", str(db)], check=True, stdout=subprocess.DEVNULL)
    ref = tmp_path / "ref.db"
    subprocess.run(args + ["--db", str(ref)], check=True, stdout=subprocess.DEVNULL)
    with open_database(db) as a, open_database(ref) as b:
        assert a.frames_done == b.frames_done == 30
        ra, rb = a.read(POINT_FIELDS + ["cos_view"]), b.read(POINT_FIELDS + ["cos_view"])
        for f in ra:
            assert ra[f].dtype == rb[f].dtype and ra[f].tobytes() == rb[f].tobytes(), f


def _fake_illuminate(scene, elements, sun, points, normals, lod=None, *, backend="auto", mu=None, **kw):
    """Unshadowed light: sky = sum of L_i w_i max(0, n.d_i), sun = DNI max(0, n.s)."""
    sky = elements.unshadowed_lux(normals).sum(axis=1)
    sun_lux = np.zeros(len(points)) if sun is None else sun.direct_normal_illuminance * np.maximum(normals @ sun.direction, 0)
    return Illuminance(sky, sun_lux, sky[:, None] * np.ones(3), np.full(len(points), len(elements), np.int32))


SKY = """[sky]
type = 5
horizontal_illuminance = {h}
[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = {dni}
[sampling]
elements = 40
"""


def _sky(tmp_path, name, h, dni):
    from skypoint.sky import load_sky

    f = tmp_path / name
    f.write_text(SKY.format(h=h, dni=dni))
    return load_sky(f), f.read_text()


def test_recolour_keeps_points_and_changes_light(small_boxes, tmp_path):
    path = dataclasses.replace(small_boxes.path, resolution=(96, 96))
    sky_a, text_a = _sky(tmp_path, "a.toml", 10000.0, 50000.0)
    sky_b, text_b = _sky(tmp_path, "b.toml", 20000.0, 0.0)
    db = tmp_path / "r.db"
    r1 = preprocess(small_boxes.scene, path, db, sky=sky_a, sky_toml=text_a, illuminate=_fake_illuminate)
    with open_database(db) as d:
        a = d.read(POINT_FIELDS + ["sky_lux", "sun_lux", "rgb"])
    r2 = preprocess(small_boxes.scene, path, db, sky=sky_b, sky_toml=text_b, illuminate=_fake_illuminate)
    assert r2.frames_acquired == 0 and r2.new_points == 0 and r2.colour.status == "coloured"
    r3 = preprocess(small_boxes.scene, path, db, sky=sky_b, sky_toml=text_b, illuminate=_fake_illuminate)
    assert r3.colour.status == "already coloured"
    with open_database(db) as d:
        b = d.read(POINT_FIELDS + ["sky_lux", "sun_lux", "indirect_lux", "rgb", "lux"])
        assert len(d.colourings()) == 2
        a_again = d.read(["sky_lux"], colouring=r1.colour.key)
        assert d.sky().horizontal_illuminance == pytest.approx(20000.0)
    for f in POINT_FIELDS:
        assert a[f].tobytes() == b[f].tobytes()
    # the same CIE type scaled 2x: luminance, hence unshadowed sky lux, doubles
    # exactly (float32 storage: 1e-6)
    np.testing.assert_allclose(b["sky_lux"], 2 * a["sky_lux"], rtol=F32_REL, atol=F32_LUX_ABS)
    assert np.all(b["sun_lux"] == 0) and a["sun_lux"].max() > 10000
    np.testing.assert_array_equal(a_again["sky_lux"], a["sky_lux"])
    # the default colouring adds one bounce: reflected light, on top of the direct
    assert b["indirect_lux"].max() > 0
    np.testing.assert_allclose(b["lux"], b["sky_lux"] + b["sun_lux"] + b["indirect_lux"], rtol=F32_REL)
    # rgb = albedo * (sky_rgb + sun + indirect) / pi with grey sky_rgb = sky_lux
    np.testing.assert_allclose(b["rgb"], b["albedo"] * (b["sky_lux"] + b["indirect_lux"])[:, None] / np.pi,
                               rtol=F32_CHAIN_REL)


def test_colouring_resumes_per_batch(small_boxes, tmp_path):
    from skypoint.preprocess.colour import colour_database

    path = dataclasses.replace(small_boxes.path, resolution=(96, 96))
    sky, text = _sky(tmp_path, "a.toml", 10000.0, 50000.0)
    preprocess(small_boxes.scene, path, tmp_path / "c.db")
    calls = []

    def failing(*args, **kw):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return _fake_illuminate(*args, **kw)

    with open_database(tmp_path / "c.db", "w") as db:
        with pytest.raises(KeyboardInterrupt):
            colour_database(db, small_boxes.scene, sky, text, illuminate=failing, batch_points=2000)
        partial = db.colourings()[0]["points_coloured"]
        assert 0 < partial < db.n_points
        rep = colour_database(db, small_boxes.scene, sky, text, illuminate=_fake_illuminate, batch_points=2000)
        assert rep.status == "resumed"
        resumed = db.read(["sky_lux", "sun_lux"])
    preprocess(small_boxes.scene, path, tmp_path / "d.db", sky=sky, sky_toml=text, illuminate=_fake_illuminate)
    with open_database(tmp_path / "d.db") as db:
        straight = db.read(["sky_lux", "sun_lux"])
    for f in resumed:
        np.testing.assert_array_equal(resumed[f], straight[f])


def test_real_engine_end_to_end(small_boxes, tmp_path, capsys):
    """The CLI with the real engine: every point lit, lux within physical bounds
    (0 < sky <= the unobstructed horizontal sky for an upward face, which is
    the most any face can get from a CIE sky brighter near the zenith)."""
    from skypoint.cli.main import main

    d = _sample_dir(small_boxes, tmp_path / "s", (64, 64))
    sky = d / "sky.toml"
    sky.write_text(sky.read_text().replace("elements = 471", "elements = 40"))
    db = tmp_path / "e.db"
    main(["preprocess", str(d / "scene.obj"), "--path", str(d / "path.json"), "--sky", str(sky), "--db", str(db),
          "--backend", "raycast", "--quiet"])
    out = capsys.readouterr().out
    assert "points" in out and "B/point" in out
    main(["points", str(db), "--out", str(tmp_path / "p.npz")])
    main(["points", str(db), "--out", str(tmp_path / "p.ply")])
    data = np.load(tmp_path / "p.npz")
    assert set(data.files) == set(POINT_FIELDS + ["sky_lux", "sun_lux", "indirect_lux", "rgb", "elements_used"])
    assert np.all(data["sky_lux"] >= 0) and np.all(data["sky_lux"] <= 15000.0 * 1.01)
    assert data["sky_lux"].mean() > 100 and data["sun_lux"].max() > 10000
    import open3d as o3d

    pc = o3d.io.read_point_cloud(str(tmp_path / "p.ply"))
    assert len(pc.points) == len(data["position"]) and pc.has_colors()


def test_refuses_other_scene_and_path(small_boxes, townscape, tmp_path, capsys):
    a = _sample_dir(small_boxes, tmp_path / "a", (48, 48))
    b = _sample_dir(townscape, tmp_path / "b", (48, 32))
    db = tmp_path / "x.db"
    from skypoint.cli.main import main

    main(["preprocess", str(a / "scene.obj"), "--path", str(a / "path.json"), "--db", str(db), "--quiet"])
    with open_database(db) as d:
        before = d.read(POINT_FIELDS)
    capsys.readouterr()
    for scene, path, what in ((b, a, "another scene"), (a, b, "another camera path")):
        code, err = _run(["preprocess", str(scene / "scene.obj"), "--path", str(path / "path.json"), "--db", str(db),
                          "--quiet"], capsys)
        assert code == 2 and err.count("\n") == 1 and f"{db}: made from {what}" in err
    with open_database(db) as d:
        after = d.read(POINT_FIELDS)
        assert d.frames_done == 30
    for f in POINT_FIELDS:
        assert before[f].tobytes() == after[f].tobytes()


def test_max_splat_px_is_recorded_and_kept(small_boxes, tmp_path, capsys):
    """--max-splat-px N: a new database records N (skypoint info shows it)
    and acquires more points than with the default reach; resuming it with
    another N is refused before any write, without N it resumes as made; an
    N outside 1-8 is one line and creates nothing."""
    from skypoint.cli.main import main

    a = _sample_dir(small_boxes, tmp_path / "a", (48, 48))
    common = [str(a / "scene.obj"), "--path", str(a / "path.json"), "--quiet"]
    main(["preprocess", *common, "--db", str(tmp_path / "d.db")])
    main(["preprocess", *common, "--db", str(tmp_path / "c.db"), "--max-splat-px", "2"])
    with open_database(tmp_path / "d.db") as d, open_database(tmp_path / "c.db") as c:
        assert (d.max_splat_px, c.max_splat_px) == (8, 2)
        assert c.n_points > d.n_points
        before = c.read(POINT_FIELDS)
    capsys.readouterr()
    main(["info", str(tmp_path / "c.db")])
    assert "at most 2 px" in capsys.readouterr().out
    code, err = _run(["preprocess", *common, "--db", str(tmp_path / "c.db"), "--max-splat-px", "3"], capsys)
    assert code == 2 and err.count("\n") == 1 and "made with --max-splat-px 2, not 3" in err
    main(["preprocess", *common, "--db", str(tmp_path / "c.db")])
    with open_database(tmp_path / "c.db") as c:
        after = c.read(POINT_FIELDS)
    for f in POINT_FIELDS:
        assert before[f].tobytes() == after[f].tobytes()
    for bad in ("0", "9"):
        code, err = _run(["preprocess", *common, "--db", str(tmp_path / "n.db"), "--max-splat-px", bad], capsys)
        assert code == 2 and err.count("\n") == 1 and "--max-splat-px must be a whole number" in err
    assert not (tmp_path / "n.db").exists()


def test_surfel_elongation_is_recorded_and_kept(small_boxes, tmp_path, capsys, monkeypatch):
    """A new database records the surfels' elongation cap (skypoint info and
    the cloud played back use it); a database resumed after the default
    changed keeps acquiring with its own, so its coverage and playback stay
    one rule; a database made before the cap was recorded reads as uncapped."""
    import sqlite3

    from skypoint import defaults
    from skypoint.cli.main import main
    from skypoint.preprocess.pipeline import acquire_frames
    from skypoint.points.cloud import cloud_from_database
    from skypoint.scene import load_scene
    from skypoint.camera.path import load_path

    a = _sample_dir(small_boxes, tmp_path / "a", (48, 48))
    scene, path = load_scene([a / "scene.obj"]), load_path(a / "path.json")
    # half the frames with the default cap, the rest after the default changed
    db = open_database(tmp_path / "e.db", "w")
    db.initialise(scene.fingerprint(), path.fingerprint(), path.to_json(),
                  {"surfel_max_elongation": repr(defaults.ACQUIRE.surfel_max_elongation)})
    acquire_frames(db, scene, path, stop_after=path.n_frames // 2)
    db.close()
    monkeypatch.setattr(defaults, "ACQUIRE", dataclasses.replace(defaults.ACQUIRE, surfel_max_elongation=7.0))
    main(["preprocess", str(a / "scene.obj"), "--path", str(a / "path.json"), "--quiet", "--db", str(tmp_path / "e.db")])
    monkeypatch.undo()
    main(["preprocess", str(a / "scene.obj"), "--path", str(a / "path.json"), "--quiet", "--db", str(tmp_path / "f.db")])
    with open_database(tmp_path / "e.db") as e, open_database(tmp_path / "f.db") as f:
        assert e.surfel_max_elongation == f.surfel_max_elongation == defaults.ACQUIRE.surfel_max_elongation
        assert e.frames_done == path.n_frames
        for field in POINT_FIELDS:      # resumed with its own cap: the same points as in one go
            assert e.read([field])[field].tobytes() == f.read([field])[field].tobytes(), field
    capsys.readouterr()
    main(["info", str(tmp_path / "f.db")])
    assert f"at most {defaults.ACQUIRE.surfel_max_elongation:g}:1 long" in capsys.readouterr().out
    # without the record (a database made before the cap): read as uncapped, as those were acquired
    c = sqlite3.connect(tmp_path / "f.db")
    c.execute("DELETE FROM meta WHERE key = 'surfel_max_elongation'")
    c.commit()
    c.close()
    with open_database(tmp_path / "f.db") as f:
        assert f.surfel_max_elongation == defaults.DATABASE.legacy_elongation
        pts = f.read(["position", "normal", "footprint", "frame"])
    capsys.readouterr()
    main(["info", str(tmp_path / "f.db")])
    assert "uncapped elongation" in capsys.readouterr().out
    # playback reads the cap from the database: colour it, then compare radii
    from skypoint.preprocess.colour import colour_database
    from skypoint.sky import load_sky

    sky = load_sky(a / "sky.toml")
    for name, want in (("f.db", defaults.DATABASE.legacy_elongation), ("e.db", defaults.ACQUIRE.surfel_max_elongation)):
        with open_database(tmp_path / name, "w") as d:
            colour_database(d, scene, sky, (a / "sky.toml").read_text(), elements=16, backend="raycast")
        with open_database(tmp_path / name) as d:
            cloud = cloud_from_database(d)
        ratio = cloud.radii[:, 0] / cloud.radii[:, 1]
        assert ratio.max() <= want * (1 + 1e-5)
        if want > defaults.ACQUIRE.surfel_max_elongation:
            assert ratio.max() > 2 * defaults.ACQUIRE.surfel_max_elongation   # grazing points stay long
    assert len(pts["position"]) == len(cloud.position)


def test_unwritable_database_location(small_boxes, tmp_path, capsys):
    a = _sample_dir(small_boxes, tmp_path / "a", (32, 32))
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    code, err = _run(["preprocess", str(a / "scene.obj"), "--path", str(a / "path.json"), "--db",
                      str(blocker / "x.db"), "--quiet"], capsys)
    assert code == 2 and err.count("\n") == 1 and "cannot create the database" in err
    assert blocker.read_text() == "a file, not a folder"


def test_corrupt_database_untouched_by_preprocess(small_boxes, tmp_path, capsys):
    a = _sample_dir(small_boxes, tmp_path / "a", (32, 32))
    db = tmp_path / "bad.db"
    db.write_bytes(os.urandom(4096))
    before = db.read_bytes()
    code, err = _run(["preprocess", str(a / "scene.obj"), "--path", str(a / "path.json"), "--db", str(db),
                      "--quiet"], capsys)
    assert code == 2 and err.count("\n") == 1 and "not a skypoint database" in err
    assert db.read_bytes() == before


def test_camera_inside_geometry_cli(tmp_path, capsys):
    """A path starting inside a box: fine (points on its inner walls), exit 0."""
    from skypoint.cli.main import main
    from skypoint.samples.geometry import boxes
    from skypoint.scene import make_scene
    from skypoint.scene.obj import write_obj

    v, t = boxes(np.array([[-1.0, -1.0, 0.0], [5.0, 5.0, 0.0]]), np.array([[1.0, 1.0, 2.0], [8.0, 8.0, 3.0]]))
    write_obj(make_scene(v, t), tmp_path / "box.obj")
    (tmp_path / "p.json").write_text(json.dumps({
        "resolution": [32, 24], "fov_y": 60, "near": 0.05, "far": 100, "fps": 10,
        "cameras": [{"eye": [0, 0, 1], "target": [0, 1, 1]}, {"eye": [0.5, 0, 1], "target": [1, 1, 1]},
                    {"eye": [3, -3, 1], "target": [6, 6, 1]}]}))
    main(["preprocess", str(tmp_path / "box.obj"), "--path", str(tmp_path / "p.json"), "--db",
          str(tmp_path / "in.db"), "--quiet"])
    assert "points" in capsys.readouterr().out
    with open_database(tmp_path / "in.db") as db:
        assert db.frames_done == 3 and db.n_points >= 32 * 24


def test_sampled_residual_is_its_own_colouring(small_boxes, tmp_path, capsys):
    """--lod-residual sampled colours the database as a colouring of its own
    (another key than the default's), named in `skypoint info`, within
    physical bounds and of the same light; naming the default residual
    (pooled on raycast) is the default's colouring."""
    from skypoint.cli.main import main

    d = _sample_dir(small_boxes, tmp_path / "s", (64, 64))
    sky = d / "sky.toml"
    db = tmp_path / "p.db"
    base = ["preprocess", str(d / "scene.obj"), "--path", str(d / "path.json"), "--sky", str(sky), "--db", str(db),
            "--backend", "raycast", "--quiet"]
    main(base)
    main(base + ["--lod-residual", "sampled"])
    capsys.readouterr()
    with open_database(db) as dbh:
        info = dbh.info()
        keys = [c["key"] for c in info["colourings"]]
        assert len(set(keys)) == 2 and all(c["completed"] for c in info["colourings"])
        assert [c["backend"] for c in info["colourings"]] == ["raycast, 1 bounce", "raycast, sampled residual, 1 bounce"]
        pooled, sampled = (dbh.read(["sky_lux"], colouring=k)["sky_lux"] for k in keys)
    assert np.all(pooled >= 0) and np.all(pooled <= 15000.0 * 1.01)
    # the same light up to the estimators' sampling noise
    assert abs(pooled.mean() / sampled.mean() - 1) < 0.01
    # naming either again finds it coloured
    main(base + ["--lod-residual", "sampled"])
    assert "already coloured" in capsys.readouterr().out
    main(base + ["--lod-residual", "pooled"])
    assert "already coloured" in capsys.readouterr().out


def test_python_api_takes_the_sky_file(small_boxes, tmp_path):
    """preprocess(sky=PATH) colours with that file and keeps its text for
    playback; a Sky without its file's text is refused before anything is
    written (the database would hold no sky for export)."""
    from skypoint.camera import load_path
    from skypoint.errors import InputError
    from skypoint.scene import load_scene
    from skypoint.sky import load_sky

    d = _sample_dir(small_boxes, tmp_path / "s", (48, 48))
    sky = d / "sky.toml"
    sky.write_text(sky.read_text().replace("elements = 471", "elements = 24"))
    scene, path = load_scene(d / "scene.obj"), load_path(d / "path.json")
    with pytest.raises(InputError, match="sky_toml="):
        preprocess(scene, path, tmp_path / "refused.db", sky=load_sky(sky))
    assert not (tmp_path / "refused.db").exists()
    report = preprocess(scene, path, tmp_path / "api.db", sky=sky, backend="raycast")
    assert report.points > 0
    with open_database(tmp_path / "api.db") as db:
        assert db.sky() is not None and db.sky().type == load_sky(sky).type   # the kept text reads back
