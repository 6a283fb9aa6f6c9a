"""The command line: contract subcommands registered, samples, one-line errors."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

CONTRACT = ["sample", "sky", "illuminance", "preprocess", "info", "points", "play", "export", "render"]


def run(*args: str, check: bool = False) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, check=check,
                          timeout=300)


def test_help_lists_contract_subcommands():
    out = run("--help", check=True).stdout
    for name in CONTRACT:
        assert f"  {name}" in out, name


def test_sample_boxes_is_the_paper_workload(tmp_path):
    from skypoint.camera.path import load_path
    from skypoint.scene import load_scene

    res = run("sample", "boxes", "--out", str(tmp_path / "b"), check=True)
    assert "30 frames at 512x512" in res.stdout
    scene = load_scene(tmp_path / "b" / "scene.obj")
    path = load_path(tmp_path / "b" / "path.json")
    assert 295_000 <= scene.n_triangles <= 300_000
    assert path.n_frames == 30 and path.resolution == (512, 512)
    assert np.all(path.eyes[:, 2] < 3.0)  # street level
    assert "type = 12" in (tmp_path / "b" / "sky.toml").read_text()


def test_samples_are_deterministic_per_seed():
    from skypoint.samples.boxes import boxes_sample
    from skypoint.samples.townscape import townscape_sample

    assert boxes_sample(5000, 3).scene.fingerprint() == boxes_sample(5000, 3).scene.fingerprint()
    assert boxes_sample(5000, 3).scene.fingerprint() != boxes_sample(5000, 4).scene.fingerprint()
    a, b = townscape_sample(2), townscape_sample(2)
    assert a.scene.fingerprint() == b.scene.fingerprint() and a.path.fingerprint() == b.path.fingerprint()


def test_townscape_is_small_and_short(tmp_path):
    run("sample", "townscape", "--out", str(tmp_path / "t"), check=True)
    data = json.loads((tmp_path / "t" / "path.json").read_text())
    seconds = len(data["cameras"]) / data["fps"]
    assert 2.0 <= seconds <= 4.0
    assert data["resolution"][0] * data["resolution"][1] <= 640 * 480


def test_triangles_option_scales_boxes(tmp_path):
    from skypoint.scene import load_scene

    run("sample", "boxes", "--out", str(tmp_path / "b"), "--triangles", "1000", check=True)
    assert 980 <= load_scene(tmp_path / "b" / "scene.obj").n_triangles <= 1000


def test_unwritable_output_is_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    res = run("sample", "townscape", "--out", str(blocker / "sub"))
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("skypoint: error: ") and str(blocker / "sub") in lines[0]


def test_debug_shows_traceback(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    res = run("--debug", "sample", "townscape", "--out", str(blocker / "sub"))
    assert res.returncode != 0 and "Traceback" in res.stderr


def test_usage_error_exits_nonzero():
    res = run("sample", "boxes")
    assert res.returncode == 2 and "--out" in res.stderr


@pytest.mark.parametrize("scene_text, path_text, message", [
    ("v 0 0 0\nv 1 0 0\nf 1 2 9\n", None, "scene.obj:3: face index 9 out of range"),
    ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", None, "scene.obj: 1 vertices are NaN or infinite"),
    ("# empty\n", None, "scene.obj: the scene has no faces"),
    (None, '{"resolution": [8, 8], "fov_y": 60, "near": 0.1, "far": 10, "fps": 24,\n "keyframes": []}',
     "path.json: a path needs at least 2 keyframes"),
    (None, '{"resolution": [8, 8],\n "fov_y": 60 60}', "path.json:2: malformed JSON"),
    (None, '{"resolution": [8, -8], "fov_y": 60, "near": 0.1, "far": 10, "fps": 24, "cameras": []}',
     "path.json: 'resolution' must be positive"),
])
def test_bad_scene_and_path_files_through_the_cli(tmp_path, scene_text, path_text, message):
    """The contract: one line on stderr naming the file (and line) and the problem, exit != 0."""
    from skypoint.samples.townscape import townscape_sample
    from skypoint.samples.writer import write_sample

    write_sample(townscape_sample(), tmp_path)
    if scene_text is not None:
        (tmp_path / "scene.obj").write_text(scene_text)
    if path_text is not None:
        (tmp_path / "path.json").write_text(path_text)
    res = run("render", str(tmp_path / "scene.obj"), "--sky", str(tmp_path / "sky.toml"), "--path",
              str(tmp_path / "path.json"), "--frame", "0", "--out", str(tmp_path / "out.png"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert not (tmp_path / "out.png").exists()
