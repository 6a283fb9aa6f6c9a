"""`skypoint play`: the window under Xvfb driven by real key events (xdotool;
CI needs `apt-get install xvfb xdotool`), and --benchmark offscreen."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint
from tolerances import F64_TRANSFORM_ABS, STUDY_SHADOW_LEVELS, STUDY_SHADOW_SHARE


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory) -> Path:
    return make_tiny_db(tmp_path_factory.mktemp("tinyplay"))


@pytest.fixture
def xvfb():
    """A private X display: Xvfb on the first free :N, killed afterwards."""
    assert shutil.which("Xvfb") and shutil.which("xdotool"), "needs Xvfb and xdotool (apt-get install xvfb xdotool)"
    for n in range(90, 130):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            break
    proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x1024x24"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    for _ in range(100):
        if Path(f"/tmp/.X11-unix/X{n}").exists():
            break
        time.sleep(0.05)
    yield f":{n}"
    proc.kill()
    proc.wait()


class Player:
    """`skypoint play` on a display; reads its `state ...` log lines."""

    def __init__(self, db: Path, display: str, shots: Path, args: tuple[str, ...] = ()):
        env = dict(os.environ, DISPLAY=display)
        self.env = env
        self.proc = subprocess.Popen([sys.executable, "-m", "skypoint", "play", str(db), "--screenshots", str(shots),
                                      *args],
                                     stderr=subprocess.PIPE, text=True, env=env)
        self.lines: list[str] = []
        self.wait_for("ready")
        self.wait_for("state")  # the initial state line
        out = subprocess.run(["xdotool", "search", "--sync", "--name", "^skypoint"], capture_output=True, text=True,
                             env=env, timeout=20)
        self.window = out.stdout.split()[-1]
        subprocess.run(["xdotool", "windowfocus", "--sync", self.window], env=env, timeout=10)

    def wait_for(self, prefix: str, timeout: float = 30.0) -> str:
        t0 = time.time()
        while time.time() - t0 < timeout:
            line = self.proc.stderr.readline()
            if not line:
                raise AssertionError(f"play exited: {''.join(self.lines)}")
            self.lines.append(line)
            if line.startswith(prefix):
                return line.strip()
        raise AssertionError(f"no '{prefix}' line in {timeout} s: {''.join(self.lines)}")

    def key(self, name: str, expect: str | None = None) -> str:
        subprocess.run(["xdotool", "key", "--window", self.window, name], env=self.env, timeout=10)
        return self.wait_for(expect or ("state" if name.lower() != "s" else "screenshot"))

    def close(self) -> int:
        subprocess.run(["xdotool", "key", "--window", self.window, "Escape"], env=self.env, timeout=10)
        rc = self.proc.wait(timeout=20)
        self.lines += self.proc.stderr.readlines()
        assert rc == 0, "".join(self.lines)
        return rc


def _state(line: str) -> dict[str, str]:
    return dict(kv.split("=") for kv in line.split()[1:])


@pytest.mark.gl
@pytest.mark.window
def test_window_pause_step_speed_exposure_and_screenshot(tiny_db, xvfb, tmp_path):
    """Real key events: pause, step, speed, exposure; the S screenshot equals
    the offscreen render of the same frame."""
    from PIL import Image

    from skypoint.render.export import open_source, path_exposure
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.gl.context import shared_context

    p = Player(tiny_db, xvfb, tmp_path)
    try:
        # Xvfb's GL is llvmpipe: auto plays with the CPU single pass
        assert any(line.startswith("ready") and line.rstrip().endswith("method cpu") for line in p.lines), p.lines
        s = _state(p.key("space"))
        assert s["playing"] == "0"
        k0 = int(s["frame"])
        assert int(_state(p.key("Right"))["frame"]) == (k0 + 1) % 6
        assert int(_state(p.key("Right"))["frame"]) == (k0 + 2) % 6
        assert int(_state(p.key("Left"))["frame"]) == (k0 + 1) % 6
        assert _state(p.key("bracketright"))["speed"] == "2"
        assert _state(p.key("bracketleft"))["speed"] == "1"
        assert _state(p.key("equal"))["stops"] == "+0.5"
        assert _state(p.key("minus"))["stops"] == "+0"
        shot = p.key("s").split(" ", 1)[1]
        frame = (k0 + 1) % 6
        assert shot.endswith(f"skypoint_frame_{frame:05d}.png")
    finally:
        assert p.close() == 0
    src = open_source(tiny_db)
    r = make_point_renderer(shared_context(), src.cloud, src.path.resolution, sky_map(src.sky))
    offscreen = r.render_srgb(View.from_path(src.path, frame), path_exposure(src.sky, src.cloud)).astype(float)
    r.release()
    window = np.asarray(Image.open(shot).convert("RGB")).astype(float)
    # the same shaders on the same llvmpipe: identical up to the last bit of rounding
    assert window.shape == offscreen.shape and np.abs(window - offscreen).mean() < 0.05


@pytest.mark.gl
@pytest.mark.window
def test_flying_leaves_the_path_and_r_returns(tiny_db, xvfb, tmp_path):
    p = Player(tiny_db, xvfb, tmp_path)
    try:
        assert _state(p.key("w"))["free"] == "1"  # W leaves the path at once
        assert _state(p.key("h"))["free"] == "1"
        back = _state(p.key("r"))
        assert back["free"] == "0" and back["playing"] == "0"
    finally:
        assert p.close() == 0


@pytest.fixture(scope="module")
def relightable_db(tmp_path_factory) -> Path:
    """The tiny townscape with stored visibility, and beside it a sky placing its sun by time."""
    db = make_tiny_db(tmp_path_factory.mktemp("tinyplaytime"), extra=("--relightable",))
    (db.parent / "when.toml").write_text(TIME_SKY)
    return db


#: The townscape's clear sky with its sun given by time at a (CRS-less) stand-in place.
TIME_SKY = """[sky]
type = 12
horizontal_illuminance = 16000.0

[sun]
latitude = 52.08
longitude = 4.31
time = 2026-03-21T12:00:00+01:00
direct_normal_illuminance = 70000.0
"""


def _shot(p: Player) -> np.ndarray:
    from PIL import Image

    time.sleep(3.0)  # the streamer recolours the resident chunks over the frames after a change
    return np.asarray(Image.open(p.key("s").split(" ", 1)[1]).convert("RGB")).astype(np.int16)


@pytest.mark.gl
@pytest.mark.window
def test_time_keys_step_the_clock_and_move_the_shadows(relightable_db, xvfb, tmp_path):
    p = Player(relightable_db, xvfb, tmp_path,
               ("--time", "2026-03-21T09:00+01:00", "--sky", str(relightable_db.parent / "when.toml")))
    try:
        s0 = _state(p.key("space"))
        assert s0["playing"] == "0" and s0["time"] == "2026-03-21T09:00+01:00"
        before = _shot(p)
        s1 = _state(p.key("period"))
        assert s1["time"] == "2026-03-21T09:15+01:00"
        for _ in range(11):  # on to noon: the shadows swing round by some 40 degrees of azimuth
            s1 = _state(p.key("period"))
        assert s1["time"] == "2026-03-21T12:00+01:00"
        assert float(s1["sun_alt"]) > float(s0["sun_alt"]) and float(s1["sun_az"]) > float(s0["sun_az"])
        after = _shot(p)
        assert _state(p.key("greater"))["time"] == "2026-03-22T12:00+01:00"
        assert _state(p.key("comma"))["time"] == "2026-03-22T11:45+01:00"
        assert _state(p.key("t"))["cycle"] == "1"
    finally:
        assert p.close() == 0
    diff = after.mean(axis=2) - before.mean(axis=2)
    # a shadow moved: walls the sun reaches at noon brighten, ones it left darken (not a global change)
    assert (diff > STUDY_SHADOW_LEVELS).mean() > STUDY_SHADOW_SHARE
    assert (diff < -STUDY_SHADOW_LEVELS).mean() > STUDY_SHADOW_SHARE


@pytest.mark.gl
@pytest.mark.window
def test_time_keys_without_visibility_say_so_once(tiny_db, xvfb, tmp_path):
    p = Player(tiny_db, xvfb, tmp_path)
    try:
        note = p.key("period", expect="time keys")
        assert "skypoint visibility DB" in note
        subprocess.run(["xdotool", "key", "--window", p.window, "period"], env=p.env, timeout=10)
        line = p.key("space")  # the next line is the space key's: the time key said nothing more
        assert line.startswith("state") and "time=" not in line
        assert sum("time keys" in ln for ln in p.lines) == 1
    finally:
        assert p.close() == 0


def test_window_without_display_is_one_line(tiny_db, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    r = subprocess.run([sys.executable, "-m", "skypoint", "play", str(tiny_db)], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "cannot open a window" in r.stderr and "--benchmark" in r.stderr


@pytest.mark.gl
def test_benchmark_prints_fps_and_points(tiny_db):
    from skypoint.db import open_database

    r = skypoint("play", str(tiny_db), "--benchmark")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    with open_database(tiny_db) as db:
        assert out["points"] == db.n_points
    assert out["fps"] > 1.0 and out["frames"] >= 6
    from skypoint.gl.context import is_software, shared_context

    assert out["method"] == ("cpu" if is_software(shared_context()) else "compute")  # what auto picks


def test_play_state_steps_and_loops():
    from skypoint.camera.path import make_path
    from skypoint.render.play_camera import PlayState

    path = make_path([[0, 0, 2], [1, 0, 2], [2, 0, 2]], [[0, 1, 2], [1, 1, 2], [2, 1, 2]], fps=10.0)
    s = PlayState(path)
    s.advance(0.25)  # 2.5 frames at 10 fps, looping over 3
    assert s.k == 2
    s.advance(0.1)
    assert s.k == 0 and s.playing
    s.step(-1)
    assert s.k == 2 and not s.playing
    s.fly(1.0, 0.0, 0.0, 0.5)  # leaves the path at frame 2 looking north (+y), 5 m forward
    np.testing.assert_allclose(s.view().eye, [2.0, 5.0, 2.0], atol=F64_TRANSFORM_ABS)
    s.back_to_path()
    np.testing.assert_allclose(s.view().eye, path.eyes[2])
