"""Inputs that used to pass and then go wrong (issue 26, items 4-8), through
the command line: one line on stderr naming the file (and line or key) and the
problem, a non-zero exit, and nothing written."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

TRIANGLE = "v 0 5 -1\nv 1 5 -1\nv 0 5 1\nf 1 2 3\n"
PATH = {"resolution": [16, 12], "fov_y": 60, "near": 0.1, "far": 100, "fps": 10,
        "cameras": [{"eye": [0, 0, 0], "target": [0, 1, 0]}]}
SKY = "[sky]\ntype = 1\nhorizontal_illuminance = {lux}\n{sampling}"


def run(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, timeout=300,
                          env=env)


def one_line(res: subprocess.CompletedProcess) -> str:
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and lines[0].startswith("skypoint: error: "), res.stderr
    return lines[0]


def preprocess(tmp_path: Path, scene: str = TRIANGLE, path: dict | None = None, mtl: str | None = None,
               scene_name: str = "scene.obj", extra: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    (tmp_path / scene_name).write_text(scene)
    if mtl is not None:
        (tmp_path / "m.mtl").write_text(mtl)
    (tmp_path / "path.json").write_text(json.dumps(PATH if path is None else path))
    return run("preprocess", str(tmp_path / scene_name), "--path", str(tmp_path / "path.json"),
               "--db", str(tmp_path / "out.db"), "--quiet", *extra)


def nothing_written(tmp_path: Path) -> bool:
    return not any(p.name.startswith("out") or p.name.startswith(".out") for p in tmp_path.iterdir())


@pytest.mark.parametrize("kd", ["nan 0.5 0.5", "-5 2 7"])
def test_mtl_kd_outside_reflectance(tmp_path, kd):
    res = preprocess(tmp_path, "mtllib m.mtl\nusemtl w\n" + TRIANGLE, mtl=f"newmtl w\nKd {kd}\n")
    assert (f"m.mtl:2: Kd must be 3 finite reflectances in [0, 1) (an error, not clamped: at 1 or more the light "
            f"bouncing between surfaces would not converge), got 'Kd {kd}'") in one_line(res)
    assert nothing_written(tmp_path)


@pytest.mark.parametrize("change, message", [
    ({"near": 1e-3, "far": 10}, "path.json: 'near' must be at least 0.01 m"),
    ({"near": 0.01, "far": 1000}, "path.json: 'far' / 'near' is 1e+05, past 80,000"),
    ({"far": 1e39}, "path.json: 'far' must be at most 4e+07 m"),
    ({"fov_y": 179.9}, "path.json: 'fov_y' must be at most 150 degrees"),
    ({"cameras": [{"eye": [1e308, 0, 0], "target": [0, 1, 0]}]}, "path.json: 'cameras[0].eye' lies 1e+308 m"),
])
def test_camera_path_past_depth_buffer_or_float32(tmp_path, change, message):
    assert message in one_line(preprocess(tmp_path, path={**PATH, **change}))
    assert nothing_written(tmp_path)


@pytest.mark.gl
def test_resolution_past_gl_limit_leaves_no_database_and_the_rerun_works(tmp_path, gl_ctx):
    side = int(gl_ctx.info["GL_MAX_TEXTURE_SIZE"]) + 1
    line = one_line(preprocess(tmp_path, path={**PATH, "resolution": [side, 2]}))
    assert f"path.json: 'resolution' {side}x2 is past this OpenGL's largest frame" in line
    assert nothing_written(tmp_path)
    assert preprocess(tmp_path).returncode == 0          # nothing blocks the corrected rerun


def test_scene_in_another_unit(tmp_path):
    res = preprocess(tmp_path, "v 0 0 0\nv 1e30 0 0\nv 0 1e30 0\nf 1 2 3\n", scene_name="big.obj")
    assert "big.obj: vertices lie up to 1e+30 m from the origin, past 1e+07 m" in one_line(res)
    assert nothing_written(tmp_path)


def test_ply_face_index_past_its_vertices(tmp_path):
    ply = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 5 0\n1 5 0\n0 5 1\n"
           "3 0 1 2\n3 0 1 7\n")
    res = preprocess(tmp_path, ply, scene_name="bad.ply")
    assert "bad.ply: face 1 (counting from 0) has vertex index 7, past the 3 vertices (0..2)" in one_line(res)
    assert nothing_written(tmp_path)


def test_a_ply_open3d_cannot_read_is_our_line_alone(tmp_path):
    """open3d prints its own warnings on stdout (with colour codes): a PLY it
    cannot read as a mesh (here a truncated one) gives our one line on stderr
    and nothing at all on stdout."""
    ply = ("ply\nformat binary_little_endian 1.0\nelement vertex 30\nproperty float x\nproperty float y\n"
           "property float z\nelement face 10\nproperty list uchar int vertex_indices\nend_header\n")
    res = preprocess(tmp_path, ply, scene_name="cut.ply")
    assert "cut.ply:" in one_line(res) and res.stdout == ""
    assert nothing_written(tmp_path)


@pytest.mark.parametrize("lux, sampling, message", [
    ("1e300", "", "sky.toml:3: [sky] horizontal_illuminance must be at most 1e+06 (lux)"),
    ("20000.0", "[sampling]\nelements = 10000000\n", "sky.toml:5: [sampling] elements must be at most 200,000"),
])
def test_sky_past_daylight_or_the_element_cap(tmp_path, lux, sampling, message):
    (tmp_path / "sky.toml").write_text(SKY.format(lux=lux, sampling=sampling))
    assert message in one_line(run("sky", str(tmp_path / "sky.toml")))
    res = preprocess(tmp_path, extra=("--sky", str(tmp_path / "sky.toml")))
    assert message in one_line(res)
    assert nothing_written(tmp_path)


def test_elements_option_is_capped_like_epsilon(tmp_path):
    res = preprocess(tmp_path, extra=("--elements", "10000000"))
    assert res.returncode == 2 and "200000" in res.stderr
    assert nothing_written(tmp_path)


@pytest.mark.parametrize("command", ["export", "play", "render"])
@pytest.mark.parametrize("stops", ["nan", "1e6", "-inf"])
def test_exposure_must_be_finite_and_sane(tmp_path, command, stops):
    args = {"export": ["export", str(tmp_path / "none.db"), "--out", str(tmp_path / "out.mp4")],
            "play": ["play", str(tmp_path / "none.db")],
            "render": ["render", str(tmp_path / "s.obj"), "--sky", str(tmp_path / "sky.toml"), "--path",
                       str(tmp_path / "p.json"), "--frame", "0", "--out", str(tmp_path / "out.png")]}[command]
    line = one_line(run(*args, f"--exposure={stops}"))
    assert f"--exposure: must be a finite number of stops from -30 to 30, got {float(stops)}" in line
    assert nothing_written(tmp_path)


def test_export_to_an_unknown_extension(tmp_path):
    line = one_line(run("export", str(tmp_path / "none.db"), "--out", str(tmp_path / "out.txt")))
    assert "out.txt: unknown output extension '.txt'; known: .mp4 (a video), or a folder name" in line
    assert nothing_written(tmp_path)


def test_export_format_given_makes_any_name_a_frame_folder(tmp_path):
    from skypoint.render.frames_io import check_format

    assert check_format("png", tmp_path / "out.txt") == "png"
    (tmp_path / "frames.v1").mkdir()
    assert check_format(None, tmp_path / "frames.v1") == "png"
    assert check_format(None, tmp_path / "frames") == "png"
    assert check_format(None, tmp_path / "fly.MP4") == "mp4"


def test_view_without_a_display(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    line = one_line(run("view", str(tmp_path / "none.db"), env=env))
    assert line == ("skypoint: error: no display to open a window on (DISPLAY is not set); use --screenshot "
                    "OUT.png to render offscreen")


@pytest.mark.parametrize("command", ["preprocess", "render"])
def test_bounces_past_the_limit_are_one_line_and_write_nothing(tmp_path, command):
    (tmp_path / "scene.obj").write_text(TRIANGLE)
    (tmp_path / "path.json").write_text(json.dumps(PATH))
    (tmp_path / "sky.toml").write_text(SKY.format(lux=10000.0, sampling=""))
    common = [str(tmp_path / "scene.obj"), "--path", str(tmp_path / "path.json"), "--sky", str(tmp_path / "sky.toml")]
    out = ["--db", str(tmp_path / "out.db")] if command == "preprocess" else ["--frame", "0", "--out",
                                                                            str(tmp_path / "out.png")]
    res = run(command, *common, *out, "--bounces", "12")
    assert one_line(res) == ("skypoint: error: --bounces: bounces must be a whole number from 0 (direct light only) "
                             "to 8 (each bounce beyond carries under 1e-4 of the light at city albedos), got 12")
    assert nothing_written(tmp_path)
