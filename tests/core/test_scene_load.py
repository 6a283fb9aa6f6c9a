"""Scene readers: OBJ/MTL labels and albedo, n-gons, combination, real cities, bad input."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from skypoint.errors import InputError
from skypoint.scene import load_scene

from tolerances import F32_REL, F32_UNIT_ABS, SRGB_8BIT_ABS


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


QUAD_OBJ = """mtllib m.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
g floor
usemtl red
f 1 2 3 4
g wall
usemtl blue
f 1/1 2/2/2 5//5
"""
MTL = "newmtl red\nKd 0.8 0.1 0.1\nnewmtl blue\nKd 0.1 0.2 0.9\n"


def test_obj_labels_albedo_and_ngon(tmp_path):
    write(tmp_path, "m.mtl", MTL)
    s = load_scene(write(tmp_path, "a.obj", QUAD_OBJ))
    assert s.n_triangles == 3  # quad fan-triangulated into 2, plus one triangle
    np.testing.assert_allclose(s.albedo[0], [0.8, 0.1, 0.1], rtol=F32_REL)
    np.testing.assert_allclose(s.albedo[2], [0.1, 0.2, 0.9], rtol=F32_REL)
    assert [s.material_names[m] for m in s.material] == ["red", "red", "blue"]
    assert [s.group_names[g] for g in s.group] == ["floor", "floor", "wall"]
    np.testing.assert_allclose(s.areas.sum(), 1.0 + 0.5)
    np.testing.assert_allclose(s.face_normals[0], [0, 0, 1])


def test_negative_indices_and_combination(tmp_path):
    a = write(tmp_path, "a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    b = write(tmp_path, "b.obj", "v 5 0 0\nv 6 0 0\nv 5 1 0\nusemtl x\nf 1 2 3\n")
    s = load_scene([a, b])
    assert s.n_triangles == 2
    np.testing.assert_array_equal(s.triangles[1], [3, 4, 5])
    assert s.vertices[s.triangles[1]].min(axis=0)[0] == 5


def test_degenerate_triangles_dropped_with_count(tmp_path):
    p = write(tmp_path, "d.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 1 2\n")
    with pytest.warns(UserWarning, match="dropped 2 degenerate"):
        s = load_scene(p)
    assert s.n_triangles == 1


def test_a_model_far_from_the_origin_loads_silently_local_to_an_origin(tmp_path):
    """Projected coordinates (4.5e5 m: RD New's northing) load without a
    warning: the vertices come local to a whole-metre origin, so float32
    downstream is exact; a model near the origin keeps origin zero and its
    vertices as written."""
    far = write(tmp_path, "far.obj", "v 85000.25 450000 3.5\nv 85001 450000 3.5\nv 85000.5 450001 4\nf 1 2 3\n")
    near = write(tmp_path, "near.obj", "v 850 450 0\nv 851 450 0\nv 850 451 0\nf 1 2 3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = load_scene(far)
        n = load_scene(near)
    assert s.origin == (85001.0, 450000.0, 3.0)
    np.testing.assert_array_equal(s.vertices + s.origin, [[85000.25, 450000, 3.5], [85001, 450000, 3.5],
                                                          [85000.5, 450001, 4]])
    assert n.origin == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(n.vertices, [[850, 450, 0], [851, 450, 0], [850, 451, 0]])


@pytest.mark.parametrize("text, message, line", [
    ("v 0 0 0\nv 1 0 0\nf 1 2 7\n", "face index 7 out of range", 3),
    ("v 0 0 0\nv 1 0\n", "vertex needs 3 coordinates", 2),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "malformed face", 4),
    ("v 0 0 0\nv 1 0 0\nf 1 2\n", "at least 3 vertices", 3),
])
def test_malformed_obj_names_line(tmp_path, text, message, line):
    p = write(tmp_path, "bad.obj", text)
    with pytest.raises(InputError, match=message) as exc:
        load_scene(p)
    assert exc.value.line == line and exc.value.path == str(p)
    assert str(exc.value).startswith(f"{p}:{line}: ")


@pytest.mark.parametrize("text, message", [
    ("# nothing\n", "no faces"),
    ("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or infinite"),
    ("v 0 0 inf\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or infinite"),
    ("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "every triangle is degenerate"),
    ("v 0 0 a\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-numeric"),
])
def test_bad_scenes(tmp_path, text, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=message):
            load_scene(write(tmp_path, "bad.obj", text))


def test_missing_and_unknown_extension(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_scene(tmp_path / "nope.obj")
    with pytest.raises(InputError, match="unknown scene extension '.xyz'; known: .glb, .gltf, .gml, .gz, .json, .jsonl, .obj, .ply, .xml"):
        load_scene(write(tmp_path, "a.xyz", "x"))


def test_ply_roundtrip_through_open3d(tmp_path):
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh.create_box(2.0, 3.0, 4.0)
    mesh.paint_uniform_color([1.0, 0.5, 0.0])
    o3d.io.write_triangle_mesh(str(tmp_path / "box.ply"), mesh)
    s = load_scene(tmp_path / "box.ply")
    assert s.n_triangles == 12
    np.testing.assert_allclose(s.areas.sum(), 2 * (2 * 3 + 3 * 4 + 2 * 4), rtol=F32_REL)
    # sRGB 0.5 decodes to linear 0.214
    np.testing.assert_allclose(s.albedo[0], [1.0, 0.2140, 0.0], atol=SRGB_8BIT_ABS)


def test_gltf_base_colour(tmp_path):
    """A hand-written glTF 2.0 triangle with a base colour factor (linear in glTF)."""
    import base64

    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    idx = np.array([0, 1, 2, 0], np.uint16).tobytes()  # padded to 4-byte alignment
    buf = pos + idx
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}}],
        "buffers": [{"byteLength": len(buf),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
    }
    p = tmp_path / "t.gltf"
    p.write_text(json.dumps(doc))
    s = load_scene(p)
    assert s.n_triangles == 1
    np.testing.assert_allclose(s.areas, [0.5], rtol=F32_REL)
    np.testing.assert_allclose(s.albedo[0], [0.2, 0.4, 0.6], atol=F32_UNIT_ABS)


@pytest.mark.parametrize("name, extra, triangles", [
    ("denhaag", ["denhaag_terrain.obj"], 35588 + 5595),
    ("rotterdam", [], 37520),
    ("ingolstadt", [], 149976),
])
def test_real_city_models_load(cities, name, extra, triangles):
    meta = json.loads((cities / name / f"{name}.json").read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # slivers in the source data are dropped with a warning
        s = load_scene([cities / name / f"{name}.obj"] + [cities / name / e for e in extra])
    # slivers under defaults.SCENE.degenerate_area_m2 may be dropped, nothing else
    assert triangles - 50 <= s.n_triangles <= triangles
    assert {"roof", "wall", "ground"} <= set(s.material_names)
    ext = s.bounds[1] - s.bounds[0]
    assert np.all(ext > 10) and ext[2] < 500, meta.get("name", name)


def test_a_readers_warnings_name_the_file(tmp_path, monkeypatch):
    """A warning raised while a file is read (numpy's, a reader's own) reaches
    the user naming that file, once; one that names it already is not
    prefixed again."""
    from skypoint.scene import READERS, make_scene

    def noisy(path):
        warnings.warn("overflow encountered in multiply", UserWarning, stacklevel=1)
        warnings.warn(f"{path}: already named", UserWarning, stacklevel=1)
        return make_scene(np.eye(3), np.array([[0, 1, 2]]), source=str(path))

    monkeypatch.setitem(READERS, ".noisy", noisy)
    f = tmp_path / "a.noisy"
    f.write_text("x")
    with pytest.warns(UserWarning) as got:
        load_scene(f)
    assert [str(w.message) for w in got] == [f"{f}: overflow encountered in multiply", f"{f}: already named"]
