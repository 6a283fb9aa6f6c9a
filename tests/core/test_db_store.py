"""The point store: codecs, schema checks, concurrent readers, and the one-line
errors of `skypoint info/points/preprocess` for bad databases."""
from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.db import open_database
from skypoint.db.codec import decode_column, decode_octahedral, encode_column, encode_octahedral
from skypoint.errors import DatabaseError

from helpers import fake_columns


def _fake_db(path: Path, rng, frames=(0, 1, 2), n=500):
    cam = make_path([(0, 0, 2), (0, 10, 2), (0, 20, 2)], [(0, 50, 2)] * 3)
    db = open_database(path, "w")
    db.initialise("scene-a", cam.fingerprint(), cam.to_json())
    for k in frames:
        db.add_frame(k, fake_columns(rng, n), 0.0)
    return db


def test_column_codec_roundtrip(rng):
    for a in (rng.normal(size=(1000, 3)).astype(np.float32), np.repeat(np.arange(10, dtype=np.int32), 100),
              rng.normal(size=(0,)).astype(np.float16)):
        codec, blob = encode_column(a)
        back = decode_column(codec, blob, a.dtype.str, a.shape[0], 1 if a.ndim == 1 else a.shape[1], "x")
        assert back.tobytes() == a.tobytes()
    codec, blob = encode_column(np.repeat(np.arange(10, dtype=np.int32), 100))
    assert codec == "shuffle-zlib" and len(blob) < 400   # runs compress ~10x


def test_octahedral_normals(rng):
    n = rng.normal(size=(10000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    back = decode_octahedral(encode_octahedral(n)).astype(np.float64)
    angle = np.arctan2(np.linalg.norm(np.cross(back, n), axis=1), np.sum(back * n, axis=1))
    # snorm16 steps of 2/65534 = 3e-5 on the octahedron, stretched at most ~2x
    # on the sphere, rounded to half a step: angles under 1e-4 rad (0.006 deg)
    assert angle.max() < 1e-4


def test_read_back_and_info(tmp_path, rng):
    db = _fake_db(tmp_path / "a.db", rng)
    info = db.info()
    assert info["points"] == 1500 and info["frames"] == 3 and info["frames_done"] == 3
    assert info["schema_version"] == 1 and info["resolution"] == [64, 64]
    data = db.read(["position", "frame", "normal"], frames=range(1, 3))
    assert data["position"].shape == (1000, 3) and set(data["frame"]) == {1, 2}
    assert db.chunks_in_box((-100, -100, -100), (100, 100, 100)) == [1, 2, 3]
    with pytest.raises(DatabaseError, match="has no colours"):
        db.read(["rgb"])
    with pytest.raises(DatabaseError, match="already in the database"):
        db.add_frame(1, fake_columns(rng, 3), 0.0)
    assert db.n_points == 1500          # the refused frame wrote nothing
    db.close()


def test_concurrent_reader(tmp_path, rng):
    """A reader opened while the writer commits sees each committed frame and,
    during a write transaction, the last committed state."""
    writer = _fake_db(tmp_path / "c.db", rng, frames=(0,))
    reader = open_database(tmp_path / "c.db", "r")
    assert reader.n_points == 500
    writer.add_frame(1, fake_columns(rng, 200), 0.0)
    assert reader.n_points == 700 and reader.frames_done == 2
    with writer.transaction() as c:
        c.execute("INSERT INTO frames VALUES (2, 0, 0.0, 'now')")
        assert reader.frames_done == 2       # uncommitted: not visible
        assert len(reader.read(["position"])["position"]) == 700
    assert reader.frames_done == 3
    reader.close()
    writer.close()


def test_no_journal_files_left(tmp_path, rng):
    """A closed database is one file: readers after the writer leave no -wal
    or -shm beside it, and a writer that resumes under an open reader still
    commits frames the reader sees (the file goes back to WAL while written)."""
    path = tmp_path / "j.db"
    _fake_db(path, rng, frames=(0,)).close()
    for _ in range(2):
        with open_database(path, "r") as r:
            assert r.n_points == 500
    assert sorted(p.name for p in tmp_path.iterdir()) == ["j.db"]
    reader = open_database(path, "r")
    writer = open_database(path, "w")
    writer.add_frame(1, fake_columns(rng, 200), 0.0)
    assert reader.n_points == 700 and reader.frames_done == 2
    writer.close()        # the reader is open: the file stays in WAL mode
    reader.close()
    with open_database(path, "w") as w:
        assert w.n_points == 700
    with open_database(path, "r") as r:
        assert r.n_points == 700 and r.frames_done == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["j.db"]


def test_newer_schema_refused(tmp_path, rng):
    _fake_db(tmp_path / "n.db", rng).close()
    c = sqlite3.connect(tmp_path / "n.db")
    c.execute("PRAGMA user_version = 99")
    c.close()
    with pytest.raises(DatabaseError, match="newer skypoint"):
        open_database(tmp_path / "n.db")


def _run(argv, capsys):
    """The real entry point: (exit code, stderr)."""
    from skypoint.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


def test_cli_info_json(tmp_path, rng, capsys):
    _fake_db(tmp_path / "i.db", rng).close()
    from skypoint.cli.main import main

    main(["info", str(tmp_path / "i.db"), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert info["points"] == 1500 and info["frames_done"] == 3 and len(info["bounds"]) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated", "newer", "missing", "sqlite-other"])
def test_bad_database_one_line(tmp_path, rng, capsys, damage):
    f = tmp_path / "bad.db"
    if damage == "garbage":
        f.write_bytes(b"this is not a database\n" * 100)
    elif damage != "missing":
        _fake_db(f, rng, frames=range(20), n=2000).close()
        if damage == "truncated":
            f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
        elif damage == "newer":
            c = sqlite3.connect(f)
            c.execute("PRAGMA user_version = 7")
            c.close()
        elif damage == "sqlite-other":
            f.unlink()
            c = sqlite3.connect(f)
            c.execute("CREATE TABLE t(x)")
            c.close()
    before = f.read_bytes() if f.exists() else None
    messages = {"garbage": "not a skypoint database", "truncated": "truncated", "newer": "newer skypoint",
                "missing": "no such database", "sqlite-other": "not a skypoint database"}
    for argv in (["info", str(f)], ["points", str(f), "--out", str(tmp_path / "o.npz")]):
        code, err = _run(argv, capsys)
        assert code == 2
        assert err.count("\n") == 1 and err.startswith(f"skypoint: error: {f}: ") and messages[damage] in err
    assert (f.read_bytes() if f.exists() else None) == before
    assert not (tmp_path / "o.npz").exists()


@pytest.mark.parametrize("key, value, why", [("max_splat_px", "abc", "not a number"),
                                             ("max_splat_px", "2.5", "not a whole number"),
                                             ("surfel_max_elongation", "nan", "not a number"),
                                             ("surfel_max_elongation", "0.5", "below 1")])
def test_bad_meta_value_one_line(tmp_path, rng, capsys, key, value, why):
    """A hand-edited database whose playback parameters are no valid number
    is named with the key, not a bare ValueError."""
    f = tmp_path / "m.db"
    _fake_db(f, rng).close()
    c = sqlite3.connect(f)
    c.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))
    c.commit()
    c.close()
    code, err = _run(["info", str(f)], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"skypoint: error: {f}: meta {key} is ") and why in err


def test_points_bad_extension(tmp_path, rng, capsys):
    _fake_db(tmp_path / "e.db", rng).close()
    code, err = _run(["points", str(tmp_path / "e.db"), "--out", str(tmp_path / "o.xyz")], capsys)
    assert code == 2
    assert err == f"skypoint: error: {tmp_path / 'o.xyz'}: unknown points format '.xyz'; use one of .npz, .ply, .las, .laz\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.db"]


def test_a_colouring_without_indirect_light_reads_it_as_zero(tmp_path, rng):
    """Colourings made before interreflection have no indirect_lux column: it
    reads as 0 and lux stays sky + sun; one with it adds it to lux."""
    db = _fake_db(tmp_path / "c.db", rng, frames=(0,), n=50)
    try:
        chunk = db.chunks()[0][0]
        light = {"sky_lux": rng.uniform(0, 1e4, 50).astype(np.float32),
                 "sun_lux": rng.uniform(0, 1e4, 50).astype(np.float32),
                 "rgb": np.zeros((50, 3), np.float32), "elements_used": np.ones(50, np.int32)}
        old = db.begin_colouring("old", "sky", True, 1.0, 471, None, "", "raycast")
        with db.transaction() as c:   # what a colouring written before indirect_lux holds
            for name in ("sky_lux", "sun_lux", "rgb", "elements_used"):
                codec, blob = encode_column(light[name])
                dtype, width = {"rgb": ("<f4", 3), "elements_used": ("<i4", 1)}.get(name, ("<f4", 1))
                c.execute("INSERT INTO colour_columns VALUES (?, ?, ?, ?, ?, ?, ?)",
                          (old, chunk, name, dtype, width, codec, blob))
        db.complete_colouring(old)
        got = db.read(["indirect_lux", "lux"], colouring="old")
        assert np.all(got["indirect_lux"] == 0)
        np.testing.assert_array_equal(got["lux"], light["sky_lux"] + light["sun_lux"])
        new = db.begin_colouring("new", "sky", True, 1.0, 471, None, "", "raycast")
        db.write_colours(new, {chunk: {**light, "indirect_lux": np.full(50, 100.0, np.float32)}})
        db.complete_colouring(new)
        got = db.read(["indirect_lux", "lux"], colouring="new")
        np.testing.assert_array_equal(got["lux"], light["sky_lux"] + light["sun_lux"] + np.float32(100.0))
    finally:
        db.close()
