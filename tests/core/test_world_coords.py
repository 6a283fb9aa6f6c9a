"""World coordinates (docs/formats.md#world-coordinates): the one origin a
scene is loaded to, the CRS its files share, camera paths in world
coordinates, the origin and CRS in a database, and `skypoint points` in world
coordinates (.npz float64, .ply doubles, .las/.laz at 1 mm with the CRS)."""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from skypoint.camera.path import load_path, make_path
from skypoint.db import open_database
from skypoint.db.codec import encode_octahedral
from skypoint.errors import InputError
from skypoint.scene import combine_scenes, load_scene, make_scene, pick_origin

#: Den Haag's sidecar offset (world = local + offset), RD New metres.
DEN_HAAG = np.array([78682.0, 457939.0, 2.0])
#: LAS coordinates step 1 mm: a read-back lies within half of it (and float rounding).
LAS_STEP_M = 0.001


def _obj(path, vertices, faces="f 1 2 3\n"):
    path.write_text("".join(f"v {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in vertices) + faces)
    return path


TRI = np.array([[-10.25, -5.5, 0.125], [10.0, -5.5, 0.125], [0.0, 7.75, 12.5]])


def test_a_model_near_the_origin_keeps_origin_zero_and_its_vertices_bit_for_bit(tmp_path):
    s = load_scene(_obj(tmp_path / "n.obj", TRI))
    assert s.origin == (0.0, 0.0, 0.0) and s.crs is None
    np.testing.assert_array_equal(s.vertices, TRI)
    # and its fingerprint is the one it always had (origin not hashed when zero)
    h = hashlib.sha256()
    for a in (s.vertices.astype(np.float64), s.triangles.astype(np.int64), s.albedo.astype(np.float32)):
        h.update(np.ascontiguousarray(a).tobytes())
    assert s.fingerprint() == h.hexdigest()[:32]


def test_a_model_in_world_coordinates_is_local_to_one_whole_metre_origin(tmp_path):
    """Two files far from (0, 0, 0): one origin for both (the bounding box's
    centre in whole metres, z the whole metre at or below the lowest point),
    world coordinates kept exactly, and the scene's fingerprint is not the
    local model's."""
    a = _obj(tmp_path / "a.obj", TRI + DEN_HAAG)
    b = _obj(tmp_path / "b.obj", TRI + DEN_HAAG + [100.0, 0.0, 3.0])
    s = load_scene([a, b])
    lo = np.minimum(TRI.min(0), TRI.min(0) + [100, 0, 3]) + DEN_HAAG
    hi = np.maximum(TRI.max(0), TRI.max(0) + [100, 0, 3]) + DEN_HAAG
    assert s.origin == (float(np.round((lo[0] + hi[0]) / 2)), float(np.round((lo[1] + hi[1]) / 2)), 2.0)
    world = np.concatenate([TRI + DEN_HAAG, TRI + DEN_HAAG + [100.0, 0.0, 3.0]])
    np.testing.assert_allclose(s.vertices + s.origin, world, rtol=0, atol=1e-9)
    assert np.abs(s.vertices).max() < 200
    local = load_scene([_obj(tmp_path / "l.obj", TRI)])
    assert s.fingerprint() != local.fingerprint()
    # a terrain read apart takes the buildings' origin
    t = load_scene([b], origin=s.origin)
    np.testing.assert_allclose(t.vertices + t.origin, world[3:], rtol=0, atol=1e-9)


def test_pick_origin_is_zero_inside_far_from_origin_m():
    from skypoint import defaults

    edge = defaults.SCENE.far_from_origin_m
    near = make_scene(TRI + [edge - 20, 0, 0], [[0, 1, 2]])
    far = make_scene(TRI + [edge + 20, 0, 0], [[0, 1, 2]])
    assert pick_origin([near]) == (0.0, 0.0, 0.0)
    assert pick_origin([far]) != (0.0, 0.0, 0.0)


def _with_crs(crs, name):
    return replace(make_scene(TRI, [[0, 1, 2]], source=name), crs=crs)


def test_files_in_two_crss_are_an_error_naming_both_files_and_both_crss():
    a, b = _with_crs("EPSG:7415", "a.city.json"), _with_crs("EPSG:25832", "b.gml")
    with pytest.raises(InputError) as exc:
        combine_scenes([a, b])
    msg = str(exc.value)
    assert msg.startswith("a.city.json: in EPSG:7415, but b.gml is in EPSG:25832") and "\n" not in msg
    # None is "unknown": it agrees with anything, and the known one is kept
    assert combine_scenes([a, _with_crs(None, "c.obj")]).crs == "EPSG:7415"
    assert combine_scenes([_with_crs(None, "c.obj"), a, _with_crs("EPSG:7415", "d.gml")]).crs == "EPSG:7415"
    # RD New + NAP and RD New alone share x and y (a model and its terrain): they combine, the first kept
    assert combine_scenes([a, _with_crs("EPSG:28992", "t.obj")]).crs == "EPSG:7415"


def test_combine_keeps_origin_and_world_coordinates():
    a = replace(make_scene(TRI, [[0, 1, 2]], source="a"), origin=(1000.0, 2000.0, 3.0), crs="EPSG:28992")
    b = replace(make_scene(TRI, [[0, 1, 2]], source="b"), origin=(1010.0, 2000.0, 0.0))
    c = combine_scenes([a, b])
    assert c.origin == a.origin and c.crs == "EPSG:28992"
    np.testing.assert_allclose(c.vertices + c.origin, np.concatenate([TRI + a.origin, TRI + b.origin]), atol=1e-12)


def test_a_camera_path_relative_to_an_origin_and_back(tmp_path):
    p = make_path([[0.5, 1.0, 1.7], [2.0, 1.0, 1.7]], [[0.5, 30.0, 1.7], [2.0, 30.0, 1.7]])
    assert p.relative_to((0.0, 0.0, 0.0)) is p and p.to_world((0, 0, 0)) is p
    w = p.to_world(DEN_HAAG)
    np.testing.assert_array_equal(w.eyes, p.eyes + DEN_HAAG)
    back = w.relative_to(DEN_HAAG)
    np.testing.assert_allclose(back.eyes, p.eyes, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.targets, p.targets, rtol=0, atol=1e-9)
    f = tmp_path / "w.json"
    f.write_text(json.dumps(w.to_json()))
    np.testing.assert_array_equal(load_path(f).eyes, w.eyes)      # JSON keeps float64 exactly


# --- databases and `skypoint points` -------------------------------------
SKY = """[sky]
type = 12
horizontal_illuminance = 15000.0
[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = 75000.0
"""


def _db(path, origin, crs, n=700, frames=2, coloured=True):
    rng = np.random.default_rng(3)
    cam = make_path([(0, -0.01 * k, 1.5) for k in range(frames)], [(0, 30, 1.5)] * frames, resolution=(64, 48))
    db = open_database(path, "w")
    extra = {"origin": json.dumps(list(origin))} | ({"crs": crs} if crs else {})
    db.initialise("scene-x", cam.fingerprint(), cam.to_json(), extra)
    for k in range(frames):
        normals = rng.normal(size=(n, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        db.add_frame(k, {"position": rng.uniform(-300, 300, (n, 3)).astype(np.float32),
                         "normal_oct": encode_octahedral(normals), "albedo": np.full((n, 3), 0.3, np.float32),
                         "triangle": rng.integers(0, 100, n).astype(np.int32),
                         "footprint": np.full(n, 0.01, np.float32), "nearest_distance": np.full(n, 20.0, np.float32),
                         "cos_view": np.ones(n, np.float16)}, 0.0)
    if coloured:
        cid = db.begin_colouring("k", "sky", False, None, 1, None, SKY, "raycast")
        db.write_colours(cid, {c: {"sky_lux": rng.uniform(0, 1e4, m).astype(np.float32),
                                   "sun_lux": rng.uniform(0, 1e5, m).astype(np.float32),
                                   "rgb": np.full((m, 3), 800.0, np.float32),
                                   "elements_used": np.ones(m, np.int32)} for c, _, m, _ in db.chunks()})
        db.complete_colouring(cid)
    db.close()
    return path


def _skypoint(*args):
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True)


def test_info_shows_origin_and_crs(tmp_path):
    db = _db(tmp_path / "w.db", DEN_HAAG.tolist(), "EPSG:7415", coloured=False)
    r = _skypoint("info", str(db), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["origin"] == DEN_HAAG.tolist() and info["crs"] == "EPSG:7415"
    with open_database(db) as d:
        local = d.read(["position"])["position"]
    np.testing.assert_allclose(info["bounds"][0], local.min(0) + DEN_HAAG, atol=1e-3)     # bounds in world ones
    r = _skypoint("info", str(db))
    assert "  origin:      (78682.000, 457939.000, 2.000)" in r.stdout and "  crs:         EPSG:7415" in r.stdout
    old = _db(tmp_path / "o.db", [0, 0, 0], None, coloured=False)
    info = json.loads(_skypoint("info", str(old), "--json").stdout)
    assert info["origin"] == [0.0, 0.0, 0.0] and info["crs"] is None


def test_a_damaged_origin_is_one_line(tmp_path):
    db = _db(tmp_path / "d.db", DEN_HAAG.tolist(), None, coloured=False)
    with open_database(db, "w") as d, d.transaction() as c:
        c.execute("UPDATE meta SET value = '[1, 2]' WHERE key = 'origin'")
    r = _skypoint("points", str(db), "--out", str(tmp_path / "p.npz"))
    assert r.returncode != 0 and r.stderr == (f"skypoint: error: {db}: meta origin is '[1, 2]', not [x, y, z] in "
                                              "metres\n")
    assert not (tmp_path / "p.npz").exists()


@pytest.fixture(scope="module")
def world_db(tmp_path_factory):
    folder = tmp_path_factory.mktemp("world")
    db = _db(folder / "w.db", DEN_HAAG.tolist(), "EPSG:7415")
    with open_database(db) as d:
        local = d.read(["position", "normal", "sky_lux", "frame", "footprint"])
    return db, local


def test_points_npz_is_float64_world(world_db, tmp_path):
    db, local = world_db
    out = tmp_path / "p.npz"
    r = _skypoint("points", str(db), "--out", str(out))
    assert r.returncode == 0, r.stderr
    data = np.load(out)
    assert data["position"].dtype == np.float64
    np.testing.assert_array_equal(data["position"], local["position"].astype(np.float64) + DEN_HAAG)
    np.testing.assert_array_equal(data["sky_lux"], local["sky_lux"])


def test_points_ply_has_double_positions(world_db, tmp_path):
    import open3d as o3d

    from skypoint.preprocess.export_points import PLY_COLOUR_VALUES, PLY_VALUES, ply_dtype

    db, local = world_db
    out = tmp_path / "p.ply"
    r = _skypoint("points", str(db), "--out", str(out))
    assert r.returncode == 0 and r.stdout == f"wrote {out}: 1400 points\n", r.stderr
    raw = out.read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    head = raw[:end].decode()
    assert "format binary_little_endian 1.0" in head and "property double x" in head
    rows = np.frombuffer(raw[end:], ply_dtype(PLY_VALUES + PLY_COLOUR_VALUES))
    world = local["position"].astype(np.float64) + DEN_HAAG
    np.testing.assert_array_equal(np.stack([rows["x"], rows["y"], rows["z"]], 1), world)
    np.testing.assert_array_equal(rows["sky_lux"], local["sky_lux"])
    np.testing.assert_array_equal(rows["frame"], local["frame"])
    pc = o3d.io.read_point_cloud(str(out))        # another reader agrees
    np.testing.assert_array_equal(np.asarray(pc.points), world)
    assert pc.has_colors() and pc.has_normals()


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_points_las_world_within_a_millimetre_with_the_crs(world_db, tmp_path, suffix):
    import laspy
    import pyproj

    db, local = world_db
    out = tmp_path / f"p{suffix}"
    r = _skypoint("points", str(db), "--out", str(out))
    assert r.returncode == 0, r.stderr
    las = laspy.read(out)
    assert las.header.point_format.id == 7 and las.header.point_count == 1400
    np.testing.assert_array_equal(las.header.scales, [LAS_STEP_M] * 3)
    np.testing.assert_array_equal(las.header.offsets, np.round(DEN_HAAG))
    world = local["position"].astype(np.float64) + DEN_HAAG
    xyz = np.stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)], 1)
    assert np.abs(xyz - world).max() <= LAS_STEP_M / 2 + 1e-9
    crs = las.header.parse_crs()
    assert crs is not None and crs.equals(pyproj.CRS.from_user_input("EPSG:7415"))
    np.testing.assert_array_equal(np.asarray(las["sky_lux"]), local["sky_lux"])
    np.testing.assert_array_equal(np.asarray(las["frame"]), local["frame"])
    np.testing.assert_array_equal(np.asarray(las["footprint"]), local["footprint"])
    normal = np.stack([np.asarray(las[c]) for c in ("NormalX", "NormalY", "NormalZ")], 1)
    np.testing.assert_array_equal(normal, local["normal"])
    assert np.asarray(las.red).max() > 0


def test_points_las_without_a_crs_has_none(tmp_path):
    import laspy

    db = _db(tmp_path / "n.db", [0, 0, 0], None, coloured=False)
    out = tmp_path / "n.las"
    assert _skypoint("points", str(db), "--out", str(out)).returncode == 0
    las = laspy.read(out)
    assert las.header.parse_crs() is None and las.header.point_count == 1400
    assert "sky_lux" not in las.point_format.dimension_names


def test_scene_files_in_two_crss_are_one_line_and_write_nothing(tmp_path, capsys, monkeypatch):
    """Through the command line (readers that say their CRS, as the CityJSON
    and CityGML ones do): one line naming both files and both CRSs, exit 2,
    no database."""
    from skypoint.cli.main import main
    from skypoint.scene import load as scene_load

    def reader(crs):
        return lambda p: replace(make_scene(TRI + DEN_HAAG, [[0, 1, 2]], source=str(p)), crs=crs)

    monkeypatch.setitem(scene_load.READERS, ".rdnew", reader("EPSG:7415"))
    monkeypatch.setitem(scene_load.READERS, ".utm", reader("EPSG:25832"))
    a, b = tmp_path / "a.rdnew", tmp_path / "b.utm"
    a.write_text("x")
    b.write_text("x")
    path = tmp_path / "p.json"
    path.write_text(json.dumps(make_path([DEN_HAAG + [0, -20, 1.7]], [DEN_HAAG]).to_json()))
    db = tmp_path / "x.db"
    with pytest.raises(SystemExit) as exc:
        main(["preprocess", str(a), str(b), "--path", str(path), "--db", str(db), "--quiet"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err == (f"skypoint: error: {a}: in EPSG:7415, but {b} is in EPSG:25832: the scene "
                                           "files must share one CRS (reproject one of them)\n")
    assert sorted(f.name for f in tmp_path.iterdir()) == ["a.rdnew", "b.utm", "p.json"]


def test_den_haag_in_its_own_coordinates_lies_where_its_sidecar_says(cities, tmp_path):
    """Den Haag's OBJ conversion moved back by its sidecar's offset, as the
    model is published (RD New): it loads local to a whole-metre origin and
    its world bounds are the sidecar's within 1 mm."""
    from skypoint.scene.obj import write_obj

    side = json.loads((cities / "denhaag" / "denhaag.json").read_text())
    offset = tuple(side["offset"]["world_minus_local"])
    local = load_scene(cities / "denhaag" / "denhaag.obj")
    assert local.origin == (0.0, 0.0, 0.0)
    write_obj(replace(local, origin=offset), tmp_path / "denhaag_rd.obj")
    world = load_scene(tmp_path / "denhaag_rd.obj")
    assert world.origin[:2] == offset[:2] and world.origin[2] == float(np.floor(side["bbox_world"]["min"][2]))
    np.testing.assert_allclose(world.world_bounds, [side["bbox_world"]["min"], side["bbox_world"]["max"]], atol=1e-3)
    assert np.abs(world.vertices).max() < 400          # float32 steps under 0.1 mm here
    assert world.n_triangles == local.n_triangles
