"""`skypoint visibility` and `skypoint relight` end to end: a database from
`preprocess --relightable` relit (the sun's shadow against its direct
colouring, the latest colouring afterwards), a visibility run killed and
resumed, and bad input (no visibility, a sky far from the scene's place, no
database): one line, a non-zero exit, no colouring written."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint
from helpers.relight import make_relight_db, one_error_line
from tolerances import SUN_LIT_DISAGREEMENT


@pytest.fixture(scope="module")
def relightable_db(tmp_path_factory) -> Path:
    return make_tiny_db(tmp_path_factory.mktemp("relightable"), extra=("--relightable",))


@pytest.mark.gl
def test_relight_follows_the_direct_sun_and_becomes_the_latest(relightable_db):
    from skypoint.db import open_database

    sky = relightable_db.parent / "sky.toml"
    r = skypoint("relight", str(relightable_db), "--sky", str(sky), "--quiet")
    assert r.returncode == 0, r.stderr
    with open_database(relightable_db) as db:
        direct, relit = db.colourings()[0], db.colourings()[-1]
        assert relit["backend"].startswith("relight") and direct["key"] != relit["key"]
        assert relit["sky_fingerprint"] == direct["sky_fingerprint"]
        a = db.read(["sun_lux"], colouring=direct["key"])["sun_lux"]
        b = db.read(["sun_lux", "sky_lux"])           # the latest: the relit one
        assert b["sky_lux"].min() >= 0 and (b["sky_lux"] > 0).mean() > 0.5
        assert np.mean((a > 0) != (b["sun_lux"] > 0)) <= SUN_LIT_DISAGREEMENT
    out = relightable_db.parent / "pts.npz"
    r = skypoint("points", str(relightable_db), "--out", str(out))
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(np.load(out)["sky_lux"], b["sky_lux"])


@pytest.mark.gl
def test_relight_again_is_a_no_op(relightable_db):
    sky = relightable_db.parent / "sky.toml"
    assert skypoint("relight", str(relightable_db), "--sky", str(sky), "--quiet").returncode == 0
    r = skypoint("relight", str(relightable_db), "--sky", str(sky), "--quiet")
    assert r.returncode == 0 and "already relit" in r.stdout, r.stdout + r.stderr


def test_visibility_killed_and_resumed_equals_an_uninterrupted_run(tmp_path):
    from skypoint.db import open_database
    from skypoint.light.sky_basis import COLUMN
    from skypoint.preprocess.visibility import compute_visibility, database_scene

    db_path, _ = make_relight_db(tmp_path, frames=12, per_frame=200)
    whole = tmp_path / "whole.db"
    shutil.copy(db_path, whole)
    with open_database(whole, "w") as db:
        compute_visibility(db, database_scene(db))
    proc = subprocess.Popen([sys.executable, "-m", "skypoint", "visibility", str(db_path), "--batch-points", "200",
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=os.environ.copy())
    done = 0
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        with open_database(db_path) as db:
            done = len(db.chunks_with_column(COLUMN))
        if done >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with open_database(db_path) as db:
        stopped = len(db.chunks_with_column(COLUMN))
    assert 2 <= stopped < 12, f"killed after {stopped} of 12 chunks"
    r = skypoint("visibility", str(db_path), "--quiet")
    assert r.returncode == 0 and "resumed" in r.stdout, r.stdout + r.stderr
    with open_database(db_path) as a, open_database(whole) as b:
        for (ca, _, n, _), (cb, _, _, _) in zip(a.chunks(), b.chunks()):
            assert np.array_equal(a.read_chunk_columns(ca, n, [COLUMN])[COLUMN],
                                  b.read_chunk_columns(cb, n, [COLUMN])[COLUMN])


def test_relight_without_visibility_says_which_command_adds_it(tmp_path):
    from skypoint.db import open_database

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=50)
    sky = tmp_path / "sky.toml"
    sky.write_text("[sky]\ntype = 1\nhorizontal_illuminance = 10000.0\n")
    msg = one_error_line(skypoint("relight", str(db_path), "--sky", str(sky)))
    assert str(db_path) in msg and "no sky visibility" in msg and "skypoint visibility DB" in msg
    with open_database(db_path) as db:
        assert db.colourings() == []


def test_relight_sky_far_from_the_scene_place(tmp_path):
    from skypoint.db import open_database

    # a scene in RD New (Den Haag): its origin and CRS in the database's meta
    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=50,
                                 meta={"origin": json.dumps([81000.0, 455000.0, 0.0]), "crs": "EPSG:28992"})
    assert skypoint("visibility", str(db_path), "--quiet").returncode == 0
    info = skypoint("info", str(db_path))
    assert info.returncode == 0 and "visibility:  1024 sky cells x 2 bits (256 B a point), 100 of 100 points" in \
        info.stdout, info.stdout + info.stderr
    sky = tmp_path / "sky.toml"
    sky.write_text("[sky]\ntype = 12\nhorizontal_illuminance = 10000.0\n\n[sun]\nlatitude = 48.76\n"
                   "longitude = 11.42\ntime = 2026-03-21T12:00:00+01:00\ndirect_normal_illuminance = 60000.0\n")
    msg = one_error_line(skypoint("relight", str(db_path), "--sky", str(sky)))
    assert "sky.toml:6:" in msg and "more than 1 degree from the scene origin" in msg and "EPSG:28992" in msg
    with open_database(db_path) as db:
        assert db.colourings() == []
    # the same file without latitude/longitude takes the scene's place and relights
    sky.write_text("[sky]\ntype = 12\nhorizontal_illuminance = 10000.0\n\n[sun]\n"
                   "time = 2026-03-21T12:00:00+01:00\ndirect_normal_illuminance = 60000.0\n")
    r = skypoint("relight", str(db_path), "--sky", str(sky), "--quiet")
    assert r.returncode == 0 and "scene origin" in r.stdout, r.stdout + r.stderr


def test_relight_and_visibility_of_a_missing_database_create_nothing(tmp_path):
    sky = tmp_path / "sky.toml"
    sky.write_text("[sky]\ntype = 1\nhorizontal_illuminance = 10000.0\n")
    for args in (("relight", str(tmp_path / "none.db"), "--sky", str(sky)), ("visibility", str(tmp_path / "none.db"))):
        msg = one_error_line(skypoint(*args))
        assert "none.db: no such database" in msg
    msg = one_error_line(skypoint("visibility", str(tmp_path / "none.db"), "--cells", "2048"))
    assert "--cells 2048 at --bits 2 takes 512 bytes a point, more than 256" in msg
    assert not (tmp_path / "none.db").exists()


def test_relight_with_more_bounces_than_stored_says_which(tmp_path):
    from skypoint.db import open_database

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=50)
    r = skypoint("visibility", str(db_path), "--bounces", "1", "--quiet")
    assert r.returncode == 0 and "bounce gathers for 1" in r.stdout, r.stdout + r.stderr
    sky = tmp_path / "sky.toml"
    sky.write_text("[sky]\ntype = 1\nhorizontal_illuminance = 10000.0\n")
    msg = one_error_line(skypoint("relight", str(db_path), "--sky", str(sky), "--bounces", "3"))
    assert str(db_path) in msg and "3 bounces" in msg and "gathers for 1" in msg and "--bounces 3" in msg
    with open_database(db_path) as db:
        assert db.colourings() == []
    r = skypoint("relight", str(db_path), "--sky", str(sky), "--bounces", "1", "--quiet")
    assert r.returncode == 0 and "1 bounce)" in r.stdout, r.stdout + r.stderr
    with open_database(db_path) as db:
        assert "1 bounce" in db.colourings()[-1]["backend"]


@pytest.mark.parametrize("args", [("--workers", "0"), ("--scheduler", "DEAD")])
def test_visibility_refuses_no_workers_and_a_dead_scheduler_before_writing(tmp_path, args):
    """`visibility --workers 0` and a scheduler nobody answers at: one line, a
    non-zero exit, and the database without any stored visibility."""
    import socket

    from skypoint.db import open_database

    db_path, _ = make_relight_db(tmp_path, frames=2, per_frame=50)
    if args[1] == "DEAD":
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]       # closed when the block ends: nobody listens there
        args = ("--scheduler", f"tcp://127.0.0.1:{port}")
    msg = one_error_line(skypoint("visibility", str(db_path), *args, "--quiet"))
    assert ("--workers" in msg) if args[0] == "--workers" else (args[1].removeprefix("tcp://") in msg and "scheduler" in msg)
    with open_database(db_path) as db:
        assert db.chunks_with_column("sky_cells") == set() and db.meta("sky_basis") is None
