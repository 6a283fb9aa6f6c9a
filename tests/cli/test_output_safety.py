"""Outputs under stress (docs/reliability.md#outputs): a full disk is one line,
a non-zero exit and nothing left behind (a writer cut short that says nothing
is caught by the read-back); killed exports leave temporaries
the next run removes; outputs take the umask's mode; the partial set of a
database still being written is named."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.db import open_database
from skypoint.db.codec import encode_octahedral


def skypoint(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True)


def _one_error_line(code: int, err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("skypoint: error:")]
    assert code == 2 and len(lines) == 1 and err.count("\n") == 1, (code, err)
    return lines[0]


def _columns(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return {"position": rng.uniform(-5, 5, (n, 3)).astype(np.float32) + np.float32([0, 30, 0]),
            "normal_oct": encode_octahedral(normals), "albedo": np.full((n, 3), 0.3, np.float32),
            "triangle": rng.integers(0, 100, n).astype(np.int32),
            "footprint": np.full(n, 0.01, np.float32), "nearest_distance": np.full(n, 20.0, np.float32),
            "cos_view": np.ones(n, np.float16)}


SKY = """[sky]
type = 12
horizontal_illuminance = 15000.0

[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = 75000.0
"""


def make_db(path: Path, n: int = 2000, frames: int = 2, written: int | None = None, coloured: bool = True,
            keep_open: bool = False):
    """A small database of random points before a camera path of `frames`
    frames (the first `written` of them committed), coloured unless not."""
    cam = make_path([(0, -float(k) * 0.01, 1.5) for k in range(frames)], [(0, 30, 1.5)] * frames,
                    resolution=(64, 48))
    db = open_database(path, "w")
    db.initialise("scene-x", cam.fingerprint(), cam.to_json())
    for k in range(frames if written is None else written):
        db.add_frame(k, _columns(n, k), 0.0)
    if coloured:
        cid = db.begin_colouring("k", "sky", False, None, 1, None, SKY, "raycast")
        db.write_colours(cid, {c: {"sky_lux": np.full(m, 1e4, np.float32), "sun_lux": np.zeros(m, np.float32),
                                   "rgb": np.full((m, 3), 800.0, np.float32),
                                   "elements_used": np.ones(m, np.int32)} for c, _, m, _ in db.chunks()})
        db.complete_colouring(cid)
    if keep_open:
        return db
    db.close()
    return path


@pytest.fixture
def full_disk(tmp_path):
    """A 1 MiB tmpfs (we are root in CI); skipped where mounting is refused."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _run(argv, capsys):
    from skypoint.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".npz", ".ply", ".las"])
def test_points_on_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, full_disk, capsys, suffix):
    db = make_db(tmp_path / "p.db", n=20_000, frames=2)
    out = full_disk / f"pts{suffix}"
    code, err = _run(["points", str(db), "--out", str(out)], capsys)
    line = _one_error_line(code, err)
    assert line.startswith(f"skypoint: error: {out}: cannot write") and "no space left on the device" in line
    assert list(full_disk.iterdir()) == []
    # and the same with room: whole and readable
    small = make_db(tmp_path / "q.db", n=1000, frames=1)
    code = _run_ok(["points", str(small), "--out", str(out)], capsys)
    assert code is None and out.stat().st_size > 0
    assert [p.name for p in full_disk.iterdir()] == [out.name]


def _run_ok(argv, capsys):
    from skypoint.cli.main import main

    main(argv)
    capsys.readouterr()


@pytest.mark.parametrize("suffix, writer", [(".ply", "write_ply"), (".las", "_write_las"), (".laz", "_write_las")])
def test_a_points_writer_cut_short_is_caught(tmp_path, capsys, monkeypatch, suffix, writer):
    """Where no tmpfs can be mounted: a writer cut short yet raising nothing
    (as a buffered writer may on a full disk) is caught by the read-back."""
    from skypoint.preprocess import export_points as ep

    real = getattr(ep, writer)

    def short_write(tmp, *args, **kw):
        real(tmp, *args, **kw)
        with open(tmp, "r+b") as f:
            f.truncate(os.path.getsize(tmp) * 2 // 3)

    monkeypatch.setattr(ep, writer, short_write)
    db = make_db(tmp_path / "p.db", n=3000, frames=1)
    out = tmp_path / "o" / f"pts{suffix}"
    out.parent.mkdir()
    code, err = _run(["points", str(db), "--out", str(out)], capsys)
    line = _one_error_line(code, err)
    assert line.startswith(f"skypoint: error: {out}: cannot write: the file came out incomplete (")
    assert list(out.parent.iterdir()) == []


def test_mp4_writer_on_a_full_disk_is_an_output_error_and_leaves_nothing(full_disk):
    from skypoint.errors import OutputError
    from skypoint.render.frames_io import MP4Writer

    rng = np.random.default_rng(0)
    w = MP4Writer(full_disk / "fly.mp4", 30.0, (320, 240))
    with pytest.raises(OutputError, match="no space left on the device") as exc:
        for _ in range(400):       # noise does not compress: past 1 MiB within a few frames
            w.write(rng.integers(0, 256, (240, 320, 3), dtype=np.uint8))
        w.close()
    assert str(exc.value).startswith(f"{full_disk / 'fly.mp4'}: cannot write")
    assert list(full_disk.iterdir()) == []


@pytest.mark.parametrize("fmt", ["png", "exr"])
def test_frames_on_a_full_disk_are_an_output_error_and_leave_whole_frames_only(full_disk, fmt):
    from skypoint.errors import OutputError
    from skypoint.render.frames_io import SequenceWriter, write_exr, write_png

    rng = np.random.default_rng(0)
    seq = SequenceWriter(full_disk / "frames", fmt)
    with pytest.raises(OutputError, match="no space left on the device"):
        for k in range(100):
            if fmt == "png":
                write_png(seq.name(k), rng.integers(0, 256, (200, 200, 3), dtype=np.uint8), clean=False)
            else:
                write_exr(seq.name(k), rng.random((200, 200, 3), np.float32), clean=False)
    names = sorted(p.name for p in (full_disk / "frames").iterdir())
    assert names and all(n.startswith("frame_") and n.endswith(f".{fmt}") for n in names)
    from PIL import Image

    from skypoint.render.frames_io import read_exr

    for n in names:            # every frame left is whole
        if fmt == "png":
            Image.open(full_disk / "frames" / n).load()
        else:
            read_exr(full_disk / "frames" / n)


def _umask_mode(umask: int, fn) -> int:
    old = os.umask(umask)
    try:
        return fn()
    finally:
        os.umask(old)


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_outputs_take_the_umask_s_mode(tmp_path, umask):
    from skypoint.preprocess.export_points import export_points
    from skypoint.render.frames_io import MP4Writer, write_exr, write_png

    db = make_db(tmp_path / "m.db", n=300, frames=1)
    want = 0o666 & ~umask

    def all_modes():
        with open_database(db) as r:
            export_points(r, tmp_path / "a.npz")
            export_points(r, tmp_path / "a.ply")
        write_png(tmp_path / "a.png", np.zeros((8, 8, 3), np.uint8))
        write_exr(tmp_path / "a.exr", np.zeros((8, 8, 3), np.float32))
        w = MP4Writer(tmp_path / "a.mp4", 30.0, (16, 16))
        w.write(np.zeros((16, 16, 3), np.uint8))
        w.close()
        return {n: (tmp_path / f"a.{n}").stat().st_mode & 0o777 for n in ("npz", "ply", "png", "exr", "mp4")}

    modes = _umask_mode(umask, all_modes)
    assert modes == dict.fromkeys(modes, want), {k: oct(v) for k, v in modes.items()}


@pytest.mark.gl
def test_a_killed_export_leaves_a_temporary_the_next_run_removes(tmp_path):
    db = make_db(tmp_path / "k.db", n=500, frames=600)
    out = tmp_path / "out" / "fly.mp4"
    out.parent.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "skypoint", "export", str(db), "--out", str(out), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    partial = []
    try:
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline and not partial:
            partial = [p for p in out.parent.iterdir() if p.stat().st_size > 0]
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert partial and partial[0].name.startswith(".fly.mp4.") and partial[0].name.endswith(".partial.mp4"), partial
    r = skypoint("export", str(db), "--out", str(out), "--quiet", "--frames", "0:3")
    assert r.returncode == 0, r.stderr
    assert [p.name for p in out.parent.iterdir()] == ["fly.mp4"]


def test_a_temporary_another_export_is_writing_is_left_alone(tmp_path):
    """Only stale temporaries go: one another process holds is kept."""
    from skypoint.atomic import PartialFile

    out = tmp_path / "a.png"
    busy = subprocess.Popen([sys.executable, "-c", "import sys, time; from skypoint.atomic import PartialFile; "
                             f"p = PartialFile({str(out)!r}); print(p.tmp, flush=True); time.sleep(60)"],
                            stdout=subprocess.PIPE, text=True)
    try:
        held = Path(busy.stdout.readline().strip())
        mine = PartialFile(out)
        assert held.exists() and mine.tmp != held
        mine.discard()
    finally:
        busy.kill()
        busy.wait()
    with PartialFile(out) as tmp:            # now stale: removed
        tmp.write_bytes(b"x")
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


def test_export_while_a_preprocess_writes_says_so(tmp_path):
    """A writer holds the database (no points yet, then no colours yet):
    export says a preprocess is writing it, not to run preprocess."""
    db = make_db(tmp_path / "w.db", frames=3, written=0, coloured=False, keep_open=True)
    try:
        r = skypoint("export", str(db.path), "--out", str(tmp_path / "f.mp4"), "--quiet")
        line = _one_error_line(r.returncode, r.stderr)
        assert line == (f"skypoint: error: {db.path}: the database has no points yet: a preprocess is writing it; "
                        "try again when it has committed frames")
        db.add_frame(0, _columns(200, 0), 0.0)
        r = skypoint("export", str(db.path), "--out", str(tmp_path / "f.mp4"), "--quiet")
        line = _one_error_line(r.returncode, r.stderr)
        assert line == (f"skypoint: error: {db.path}: the database has no colours yet: a preprocess is writing it; "
                        "try again when its colouring is complete")
    finally:
        db.close()
    assert not (tmp_path / "f.mp4").exists()
    r = skypoint("export", str(db.path), "--out", str(tmp_path / "f.mp4"), "--quiet")
    assert "run `skypoint preprocess" in _one_error_line(r.returncode, r.stderr)


def test_points_of_a_database_being_written_warns_it_is_partial(tmp_path):
    db = make_db(tmp_path / "w.db", n=100, frames=4, written=2, keep_open=True)
    out = tmp_path / "p.npz"
    try:
        r = skypoint("points", str(db.path), "--out", str(out))
    finally:
        db.close()
    assert r.returncode == 0, r.stderr
    assert r.stderr == (f"skypoint: warning: {db.path}: 2 of 4 frames committed (a preprocess is still writing it); "
                        f"{out} holds those frames' points only\n")
    assert len(np.load(out)["position"]) == 200
    r = skypoint("points", str(db.path), "--out", str(out))       # stopped, not finished
    assert r.returncode == 0 and "its preprocess did not finish; rerun it to finish" in r.stderr


def test_numpy_warnings_name_the_output(tmp_path, monkeypatch):
    """A numpy warning while the points are written (here from a tone map
    fed an overflow) is re-issued naming the output; open3d prints nothing."""
    from skypoint.preprocess.export_points import export_points
    from skypoint.points import tonemap

    real = tonemap.tone_map

    def overflowing(rgb, k):
        np.full(3, 1e39).astype(np.float32)        # numpy: "overflow encountered in cast"
        return real(rgb, k)

    monkeypatch.setattr(tonemap, "tone_map", overflowing)
    db = make_db(tmp_path / "n.db", n=100, frames=1)
    out = tmp_path / "n.ply"
    with open_database(db) as r, pytest.warns(RuntimeWarning) as seen:
        export_points(r, out)
    assert [str(w.message) for w in seen] == [f"{out}: overflow encountered in cast"]


def test_open3d_prints_nothing_on_stdout(tmp_path):
    db = make_db(tmp_path / "n.db", n=100, frames=1)
    out = tmp_path / "n.ply"
    r = skypoint("points", str(db), "--out", str(out))
    assert r.returncode == 0 and r.stdout == f"wrote {out}: 100 points\n" and r.stderr == ""
