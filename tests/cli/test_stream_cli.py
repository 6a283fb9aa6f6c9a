"""`play --memory` and `export --memory` from the command line: the budget
line, a budget too small for a frame, and a database another process is
writing (play what is committed)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import fake_columns, skypoint
from helpers.stream import make_stream_db

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return make_stream_db(tmp_path_factory.mktemp("stream_cli"), 200_000, 12)


def test_budget_too_small_says_the_smallest_that_works(db):
    r = skypoint("play", str(db), "--benchmark", "--memory", "3MB", "--method", "cpu")
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if not ln.startswith("memory:")]
    assert len(lines) == 1 and "--memory" in lines[0] and "the smallest that works" in lines[0], r.stderr
    smallest = lines[0].rsplit("--memory ", 1)[1]
    ok = skypoint("play", str(db), "--benchmark", "--memory", smallest, "--method", "cpu")
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["stream"]["peak_resident_bytes"] <= int(smallest[:-2]) * 1024**2


def test_bad_memory_value(db):
    r = skypoint("export", str(db), "--out", str(db.parent / "x"), "--format", "png", "--memory", "lots")
    assert r.returncode != 0 and "--memory" in r.stderr and "Traceback" not in r.stderr
    assert not (db.parent / "x").exists()


def test_default_budget_printed_and_streamed(db):
    r = skypoint("play", str(db), "--benchmark", "--method", "cpu")
    assert r.returncode == 0, r.stderr
    assert "memory: streaming within" in r.stderr and "the default" in r.stderr
    out = json.loads(r.stdout)
    assert out["points"] == 200_000 and out["stream"]["memory_bytes"] > 0


def test_plays_what_is_committed_while_a_writer_holds_the_database(tmp_path):
    from skypoint.db import open_database

    db = make_stream_db(tmp_path, 150_000, 12, only=range(0, 8))
    with open_database(db, mode="w") as w:
        committed = w.n_points
        w.add_frame(8, fake_columns(np.random.default_rng(1), 500), 0.0)  # committed, not coloured
        with w.transaction() as c:  # and a frame being written, not committed
            c.execute("INSERT INTO chunks(frame, n, first_point) VALUES (9, 10, 0)")
            r = skypoint("export", str(db), "--out", str(tmp_path / "f"), "--format", "png", "--frames", "0:3",
                         "--quiet")
            b = skypoint("play", str(db), "--benchmark", "--method", "cpu")
    assert r.returncode == 0, r.stderr
    assert "still being written" in r.stderr
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == [f"frame_{k:05d}.png" for k in range(3)]
    assert b.returncode == 0, b.stderr
    assert json.loads(b.stdout)["points"] == committed + 500
