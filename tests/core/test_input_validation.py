"""Inputs that used to pass validation and then go wrong (issue 26, items 4-8),
at library level: each is read right or refused with the file and line/key."""
from __future__ import annotations

import numpy as np
import pytest

from skypoint.errors import InputError
from skypoint.scene import load_scene

CLEAN_OBJ = """v 0 0 0
v 10 0 0
v 10 10 0
v 0 10 0
f -4 -3 -2
v 0 0 5
v 10 0 5
v 10 10 5
f -3 -2 -1
f 1 3 4
"""

# The same scene as CLEAN_OBJ written with tabs, leading blanks and a continuation line.
MESSY_OBJ = """v 0 0 0
  v\t10\t0\t0
\tv 10  10 0
v 0 10 0
 f\t-4 -3\t-2
v 0 0 5
v\t10 0 5
v 10 \\
  10 5
f -3 -2 -1
   f 1 3 4
"""


def test_obj_whitespace_and_continuations_read_as_other_readers_do(tmp_path):
    (tmp_path / "clean.obj").write_text(CLEAN_OBJ)
    (tmp_path / "messy.obj").write_text(MESSY_OBJ)
    clean, messy = load_scene(tmp_path / "clean.obj"), load_scene(tmp_path / "messy.obj")
    assert messy.vertices.shape == (7, 3)
    np.testing.assert_array_equal(messy.vertices, clean.vertices)
    np.testing.assert_array_equal(messy.triangles, clean.triangles)
    # the relative indices land on the vertices just before each face
    np.testing.assert_array_equal(messy.corners[1], [[0, 0, 5], [10, 0, 5], [10, 10, 5]])


def test_obj_line_numbers_survive_continuations(tmp_path):
    (tmp_path / "s.obj").write_text("v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(InputError, match=r"s\.obj:5: face index 9"):
        load_scene(tmp_path / "s.obj")


@pytest.mark.parametrize("kd", ["nan 0.5 0.5", "-5 2 7", "0.5 inf 0.5", "1.5", "0.2 0.2 -0.01", "1 1 1",
                                "0.5 1.0 0.5"])
def test_mtl_kd_outside_reflectance_is_an_error_at_its_line(tmp_path, kd):
    (tmp_path / "m.mtl").write_text(f"newmtl wall\n# a comment\nKd {kd}\n")
    (tmp_path / "s.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wall\nf 1 2 3\n")
    with pytest.raises(InputError, match=r"m\.mtl:3: Kd must be 3 finite reflectances in \[0, 1\) "
                                         r"\(an error, not clamped: at 1 or more the light bouncing between "
                                         r"surfaces would not converge\)"):
        load_scene(tmp_path / "s.obj")


def test_mtl_kd_just_under_one_and_zero_are_reflectances(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl white\nKd 0.99 0.99 0.99\nnewmtl black\nKd 0 0 0\n")
    (tmp_path / "s.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl white\nf 1 2 3\n"
                                    "usemtl black\nf 1 3 2\n")
    np.testing.assert_allclose(load_scene(tmp_path / "s.obj").albedo, [[0.99, 0.99, 0.99], [0, 0, 0]], rtol=1e-6)


BASE_PATH = {"resolution": [64, 48], "fov_y": 60.0, "near": 0.1, "far": 100.0, "fps": 24,
             "cameras": [{"eye": [0, 0, 2], "target": [10, 0, 2]}]}


@pytest.mark.parametrize("change, message", [
    ({"near": 1e-3, "far": 10.0}, r"'near' must be at least 0\.01 m"),
    ({"near": 0.01, "far": 1000.0}, r"'far' / 'near' is 1e\+05, past 80,000: the 24-bit depth buffer"),
    ({"far": 1e39}, r"'far' must be at most 4e\+07 m"),
    ({"fov_y": 179.9}, r"'fov_y' must be at most 150 degrees"),
    ({"cameras": [{"eye": [1e308, 0, 2], "target": [10, 0, 2]}]}, r"'cameras\[0\]\.eye' lies 1e\+308 m from the "
                                                                   r"origin, past 1e\+07 m"),
    ({"cameras": [{"eye": [0, 0, 2], "target": [0, -2e7, 2]}]}, r"'cameras\[0\]\.target' lies 2e\+07 m"),
])
def test_camera_path_past_depth_buffer_and_float32_is_refused_with_file_and_key(tmp_path, change, message):
    import json

    from skypoint.camera.path import load_path

    (tmp_path / "path.json").write_text(json.dumps({**BASE_PATH, **change}))
    with pytest.raises(InputError, match=rf"path\.json: {message}"):
        load_path(tmp_path / "path.json")


def test_camera_path_at_the_bounds_is_accepted(tmp_path):
    import json

    from skypoint.camera.path import load_path

    edge = {**BASE_PATH, "near": 0.01, "far": 800.0, "fov_y": 150,
            "cameras": [{"eye": [1e7, -1e7, 2], "target": [1e7 - 10, -1e7, 2]}]}
    (tmp_path / "path.json").write_text(json.dumps(edge))
    assert load_path(tmp_path / "path.json").far == 800.0


class _Ctx:
    info = {"GL_MAX_TEXTURE_SIZE": 4096, "GL_MAX_RENDERBUFFER_SIZE": 8192, "GL_MAX_VIEWPORT_DIMS": (8192, 2048),
            "GL_RENDERER": "test"}


def test_frame_size_is_checked_against_every_gl_limit():
    from skypoint.gl.context import check_frame_size

    check_frame_size((4096, 2048), _Ctx())
    with pytest.raises(InputError, match=r"p\.json: 'resolution' 4097x10 is past this OpenGL's largest frame, "
                                         r"4096x2048"):
        check_frame_size((4097, 10), _Ctx(), "p.json")
    with pytest.raises(InputError, match="10x2049"):
        check_frame_size((10, 2049), _Ctx())


@pytest.mark.gl
def test_resolution_past_gl_limit_fails_before_the_database_is_made(tmp_path, gl_ctx):
    from skypoint.camera.path import make_path
    from skypoint.preprocess.pipeline import preprocess
    from skypoint.scene import make_scene

    side = int(gl_ctx.info["GL_MAX_TEXTURE_SIZE"]) + 1
    scene = make_scene([[0, 5, -1], [1, 5, -1], [0, 5, 1]], [[0, 1, 2]])
    path = make_path([[0, 0, 0]], [[0, 1, 0]], resolution=(side, 2))
    with pytest.raises(InputError, match=rf"'resolution' {side}x2 is past this OpenGL's largest frame"):
        preprocess(scene, path, tmp_path / "p.db")
    assert list(tmp_path.iterdir()) == []


SKY = """[sky]
type = 12
horizontal_illuminance = {lux}

[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = {dni}
{sampling}"""


@pytest.mark.parametrize("lux, dni, sampling, message", [
    (1e300, 0.0, "", r"sky\.toml:3: \[sky\] horizontal_illuminance must be at most 1e\+06 \(lux\)"),
    (20000.0, 1e300, "", r"sky\.toml:8: \[sun\] direct_normal_illuminance must be within \[0, 1e\+06\]"),
    (20000.0, 0.0, "\n[sampling]\nelements = 10000000\n",
     r"sky\.toml:11: \[sampling\] elements must be at most 200,000 \(the cap an epsilon has\)"),
])
def test_sky_past_daylight_or_element_cap_is_refused_at_its_key(tmp_path, lux, dni, sampling, message):
    from skypoint.sky import load_sky

    (tmp_path / "sky.toml").write_text(SKY.format(lux=lux, dni=dni, sampling=sampling))
    with pytest.raises(InputError, match=message):
        load_sky(tmp_path / "sky.toml")


def test_split_caps_elements_like_epsilon(tmp_path):
    from skypoint.sky import load_sky, split_sky

    (tmp_path / "sky.toml").write_text(SKY.format(lux=20000.0, dni=0.0, sampling=""))
    with pytest.raises(InputError, match="must be at most 200,000"):
        split_sky(load_sky(tmp_path / "sky.toml"), elements=10_000_000)


def test_scene_in_another_unit_is_refused_with_its_file(tmp_path):
    (tmp_path / "big.obj").write_text("v 0 0 0\nv 1e30 0 0\nv 0 1e30 0\nf 1 2 3\n")
    with pytest.raises(InputError, match=r"big\.obj: vertices lie up to 1e\+30 m from the origin, past 1e\+07 m"):
        load_scene(tmp_path / "big.obj")
