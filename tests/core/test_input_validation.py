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


@pytest.mark.parametrize("kd", ["nan 0.5 0.5", "-5 2 7", "0.5 inf 0.5", "1.5", "0.2 0.2 -0.01"])
def test_mtl_kd_outside_reflectance_is_an_error_at_its_line(tmp_path, kd):
    (tmp_path / "m.mtl").write_text(f"newmtl wall\n# a comment\nKd {kd}\n")
    (tmp_path / "s.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wall\nf 1 2 3\n")
    with pytest.raises(InputError, match=r"m\.mtl:3: Kd must be 3 finite reflectances in \[0, 1\] "
                                         r"\(an error, not clamped\)"):
        load_scene(tmp_path / "s.obj")


def test_mtl_kd_of_one_and_zero_are_reflectances(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl white\nKd 1 1 1\nnewmtl black\nKd 0 0 0\n")
    (tmp_path / "s.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl white\nf 1 2 3\n"
                                    "usemtl black\nf 1 3 2\n")
    np.testing.assert_array_equal(load_scene(tmp_path / "s.obj").albedo, [[1, 1, 1], [0, 0, 0]])
