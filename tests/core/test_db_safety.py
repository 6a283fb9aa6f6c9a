"""The database's promises under stress (docs/reliability.md): one writer
(a second is refused at any moment, by creation race or later), a killed
writer does not block the resume, an interrupted WAL checkpoint is recovered
by SQLite rather than refused as truncated, and read-only or locked files
are named as such."""
from __future__ import annotations

import json
import multiprocessing
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.db import open_database
from skypoint.db.store import WRITER_BUSY
from skypoint.errors import DatabaseError

from helpers import fake_columns

RACE_PAIRS = 24


def _columns(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    return fake_columns(np.random.default_rng(seed), n)


CAM = make_path([(0, 0, 2), (0, 10, 2), (0, 20, 2)], [(0, 50, 2)] * 3)


def _write_three_frames(db, n=400, pause=0.0) -> None:
    db.initialise("scene-a", CAM.fingerprint(), CAM.to_json())
    for k in range(db.frames_done, 3):
        db.add_frame(k, _columns(n, k), 0.0)
        time.sleep(pause)


def _racer(path: str, barrier, results, jitter: float) -> None:
    """One of two writers started together on a new database."""
    barrier.wait()
    time.sleep(jitter)
    try:
        db = open_database(path, "w")
    except DatabaseError as exc:
        results.put(("refused", str(exc)))
        return
    try:
        _write_three_frames(db, pause=0.02)
        db.close()
        results.put(("ok", ""))
    except Exception as exc:  # noqa: BLE001 - reported to the test
        results.put(("error", repr(exc)))


def _integrity(path: Path) -> str:
    c = sqlite3.connect(path)
    try:
        return c.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        c.close()


def test_two_writers_racing_on_a_new_database_one_is_refused(tmp_path):
    """RACE_PAIRS pairs of processes open the same new database for writing
    at once (with a random few ms between them, so both the creation race and
    the later open are hit): every time exactly one writes, the other is
    refused with WRITER_BUSY, and the file passes integrity_check."""
    ctx = multiprocessing.get_context("fork")
    rng = random.Random(26)
    for i in range(RACE_PAIRS):
        path = tmp_path / f"race{i}.db"
        barrier, results = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_racer, args=(str(path), barrier, results, rng.uniform(0, 0.01)))
                 for _ in range(2)]
        for p in procs:
            p.start()
        outcomes = sorted(results.get(timeout=60) for _ in procs)
        for p in procs:
            p.join(60)
        assert [o[0] for o in outcomes] == ["ok", "refused"], (i, outcomes)
        assert outcomes[1][1] == f"{path}: {WRITER_BUSY}"
        assert _integrity(path) == "ok"
        with open_database(path) as db:
            assert db.frames_done == 3 and db.n_points == 1200
        assert sorted(f.name for f in tmp_path.iterdir() if f.name.startswith(f"race{i}.")
                      or f.name.startswith(f".race{i}.")) == [f"race{i}.db"]


def test_a_second_writer_is_refused_while_the_first_colours(tmp_path):
    """Later in the run (colouring, here any write after the first frames):
    the second writer is refused before it writes, not by IntegrityError."""
    path = tmp_path / "w.db"
    first = open_database(path, "w")
    _write_three_frames(first)
    with pytest.raises(DatabaseError) as exc:
        open_database(path, "w")
    assert str(exc.value) == f"{path}: {WRITER_BUSY}"
    with open_database(path) as reader:              # readers are never refused
        assert reader.frames_done == 3 and reader.being_written
    first.close()
    with open_database(path) as reader:
        assert not reader.being_written
    with open_database(path, "w") as again:          # released on close
        assert again.frames_done == 3


def _hold_writer(path: str) -> None:
    db = open_database(path, "w")
    db.initialise("scene-a", CAM.fingerprint(), CAM.to_json())
    db.add_frame(0, _columns(300), 0.0)
    print("holding", flush=True)  # noqa: T201 - the parent process waits for this line
    time.sleep(600)


def test_a_killed_writer_does_not_block_the_resume(tmp_path):
    path = tmp_path / "k.db"
    code = ("import sys; sys.path[:0] = [%r, %r]; import test_db_safety as t; t._hold_writer(%r)"
            % (str(Path(__file__).parent), str(Path(__file__).parents[1]), str(path)))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "holding"
        with pytest.raises(DatabaseError, match="another skypoint preprocess is writing"):
            open_database(path, "w")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    with open_database(path, "w") as db:             # the OS dropped the lock with the process
        _write_three_frames(db)
    assert _integrity(path) == "ok"


def _run(argv, capsys):
    from skypoint.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


CLI_PAIRS = 3


@pytest.mark.gl
def test_two_preprocess_commands_racing_one_is_refused_in_one_line(small_boxes, tmp_path):
    """The race through the command line: two `skypoint preprocess` started
    together on a new --db; one builds it, the other exits 2 with one line."""
    import dataclasses

    from skypoint.samples.writer import write_sample

    p = small_boxes.path
    short = dataclasses.replace(p, eyes=p.eyes[:8], targets=p.targets[:8], resolution=(64, 64))
    files = write_sample(dataclasses.replace(small_boxes, path=short), tmp_path / "s")
    for i in range(CLI_PAIRS):
        db = tmp_path / f"cli{i}.db"
        argv = [sys.executable, "-m", "skypoint", "preprocess", str(files["scene"]), "--path", str(files["path"]),
                "--db", str(db), "--quiet"]
        procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
        done = sorted((p.wait(300), *p.communicate()) for p in procs)
        (ok, _, _), (refused, _, err) = done
        assert ok == 0 and refused == 2, done
        assert err == f"skypoint: error: {db}: {WRITER_BUSY}\n"
        assert _integrity(db) == "ok"
        with open_database(db) as r:
            assert r.frames_done == 8


# --- interrupted checkpoints (docs/reliability.md#checkpoints) ---------------
BIG_FRAMES, BIG_POINTS = 40, 25_000     # ~40 MB of pages in the -wal: a checkpoint long enough to kill inside


def _checkpointer(path: str) -> None:
    """A writer that puts every page in the -wal, then checkpoints it all."""
    db = open_database(path, "w")
    db._conn.execute("PRAGMA wal_autocheckpoint = 0")
    cam = make_path([(0, 0, 2)] * BIG_FRAMES, [(0, 50, 2)] * BIG_FRAMES)
    db.initialise("scene-big", cam.fingerprint(), cam.to_json())
    for k in range(BIG_FRAMES):
        db.add_frame(k, _columns(BIG_POINTS, k), 0.0)
    print("checkpointing", flush=True)  # noqa: T201 - the parent process waits for this line
    db._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    print("checkpointed", flush=True)  # noqa: T201 - the parent process waits for this line
    time.sleep(600)


def _header_short(path: Path) -> bool:
    from skypoint.db.store import check_header

    return check_header(path) is not None


def _child(fn: str, path: Path) -> subprocess.Popen:
    code = ("import sys; sys.path[:0] = [%r, %r]; import test_db_safety as t; t.%s(%r)"
            % (str(Path(__file__).parent), str(Path(__file__).parents[1]), fn, str(path)))
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


def test_a_writer_killed_inside_a_checkpoint_resumes_and_reads(tmp_path, capsys):
    """SIGKILL a writer while `wal_checkpoint` copies pages into the file (page
    1, with the new page count, goes first, so the file is shorter than its
    header says while the -wal holds the rest): `info` and the resume work,
    and the resumed file passes integrity_check."""
    from skypoint.db.store import _has_wal

    hit = None
    for attempt in range(6):
        path = tmp_path / f"ck{attempt}.db"
        proc = _child("_checkpointer", path)
        try:
            assert proc.stdout.readline().strip() == "checkpointing"
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and not _header_short(path):
                pass
            proc.send_signal(signal.SIGKILL)
        finally:
            proc.kill()
            proc.wait()
        if _header_short(path) and _has_wal(path):
            hit = path
            break
    assert hit is not None, "no kill landed inside the checkpoint"
    from skypoint.cli.main import main

    capsys.readouterr()
    main(["info", str(hit), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert info["frames_done"] == BIG_FRAMES and info["points"] == BIG_FRAMES * BIG_POINTS
    with open_database(hit, "w") as db:       # the resume opens it for writing
        assert db.frames_done == BIG_FRAMES
    assert not _header_short(hit) and not _has_wal(hit) and _integrity(hit) == "ok"


def _simulated_half_checkpoint(tmp_path: Path) -> Path:
    """The same state built from files: the pages in the -wal, then the file
    as a checkpoint leaves it part-way (the checkpointed file cut short)."""
    path = tmp_path / "half.db"
    db = open_database(path, "w")
    db._conn.execute("PRAGMA wal_autocheckpoint = 0")
    db.initialise("scene-a", CAM.fingerprint(), CAM.to_json())
    for k in range(3):
        db.add_frame(k, _columns(20_000, k), 0.0)
    wal = Path(f"{path}-wal").read_bytes()
    db._conn.execute("PRAGMA wal_checkpoint(PASSIVE)")
    full = path.read_bytes()
    db._lock_fd, fd = None, db._lock_fd
    db._conn.close()          # no checkpoint-on-close: the -wal stays
    os.close(fd)
    Path(f"{path}-wal").write_bytes(wal)
    Path(f"{path}-shm").unlink(missing_ok=True)
    path.write_bytes(full[: len(full) // 2])
    return path


def test_a_half_checkpointed_file_is_recovered_not_refused(tmp_path, capsys):
    path = _simulated_half_checkpoint(tmp_path)
    assert _header_short(path)
    from skypoint.cli.main import main

    main(["info", str(path)])
    out = capsys.readouterr()
    assert "3 of 3 acquired" in out.out and out.err == ""
    with open_database(path, "w") as db:
        assert db.n_points == 60_000
    assert not _header_short(path) and _integrity(path) == "ok"


def test_a_truncated_file_without_its_wal_is_still_refused(tmp_path, capsys):
    path = _simulated_half_checkpoint(tmp_path)
    Path(f"{path}-wal").unlink()
    for argv in (["info", str(path)], ["points", str(path), "--out", str(tmp_path / "o.npz")]):
        code, err = _run(argv, capsys)
        assert code == 2 and err.count("\n") == 1 and err.startswith(f"skypoint: error: {path}: the database is "
                                                                      "truncated (")


def _cycling_writer(path: str) -> None:
    """A writer that checkpoints again and again (a big -wal each time)."""
    db = open_database(path, "w")
    db._conn.execute("PRAGMA wal_autocheckpoint = 0")
    cam = make_path([(0, 0, 2)] * 400, [(0, 50, 2)] * 400)
    db.initialise("scene-c", cam.fingerprint(), cam.to_json())
    print("writing", flush=True)  # noqa: T201 - the parent process waits for this line
    for k in range(400):
        db.add_frame(k, _columns(20_000, k % 7), 0.0)
        if k % 4 == 3:
            db._conn.execute("PRAGMA wal_checkpoint(PASSIVE)")
    db.close()


def test_readers_opening_during_checkpoints_are_never_refused(tmp_path):
    path = tmp_path / "cyc.db"
    proc = _child("_cycling_writer", path)
    opened = short_seen = 0
    try:
        assert proc.stdout.readline().strip() == "writing"
        deadline = time.monotonic() + 40
        while proc.poll() is None and time.monotonic() < deadline:
            short_seen += _header_short(path)
            with open_database(path) as db:    # raises if refused
                assert db.frames_done >= 0
            opened += 1
    finally:
        proc.kill()
        proc.wait()
    assert opened > 50, opened


# --- read-only and locked files: named as such -------------------------------
def _skypoint(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True)


def test_a_read_only_database_is_named_read_only(tmp_path, capsys):
    mnt = tmp_path / "ro"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)]).returncode != 0:
        pytest.skip("cannot mount a tmpfs")
    try:
        path = mnt / "r.db"
        with open_database(path, "w") as db:
            _write_three_frames(db)
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        with open_database(path) as r:                # reading works
            assert r.frames_done == 3
        with pytest.raises(DatabaseError) as exc:
            open_database(path, "w")
        assert str(exc.value).startswith(f"{path}: the database is read-only (")
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _hold_exclusive(path: str) -> None:
    """Another program (not skypoint) holding SQLite's exclusive lock."""
    c = sqlite3.connect(path, isolation_level=None)
    c.execute("BEGIN EXCLUSIVE")
    print("locked", flush=True)  # noqa: T201 - the parent process waits for this line
    time.sleep(float(os.environ.get("HOLD_S", "600")))
    c.execute("COMMIT")
    c.close()


def test_a_lock_another_program_holds_is_announced_then_waited_for(tmp_path):
    path = tmp_path / "l.db"
    with open_database(path, "w") as db:
        _write_three_frames(db)
    os.environ["HOLD_S"] = "5"
    try:
        proc = _child("_hold_exclusive", path)
    finally:
        del os.environ["HOLD_S"]
    try:
        assert proc.stdout.readline().strip() == "locked"
        r = _skypoint("info", str(path))
    finally:
        proc.wait(30)
    assert r.returncode == 0, r.stderr
    assert r.stderr == f"skypoint: warning: {path}: locked by another program; waiting up to 30 s for it\n"


def test_a_lock_held_past_the_wait_is_one_line(tmp_path, capsys, monkeypatch):
    from skypoint.db import store

    path = tmp_path / "l.db"
    with open_database(path, "w") as db:
        _write_three_frames(db)
    monkeypatch.setattr(store, "LOCK_NOTICE_S", 0.2)
    monkeypatch.setattr(store, "LOCK_WAIT_S", 0.5)
    proc = _child("_hold_exclusive", path)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.warns(UserWarning, match="locked by another program; waiting up to 0.5 s"):
            code, err = _run(["info", str(path)], capsys)
    finally:
        proc.kill()
        proc.wait()
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"skypoint: error: {path}: the database is locked by another program (")
