"""Issue 21: CityJSON, CityJSONSeq and CityGML read from the cities' source
files give the triangles (area per class) and bounds of the OBJ conversions
beside them; CRS forms; materials. Bad input: tests/cli/test_city_bad_input.py."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from helpers import CITIES
from skypoint.errors import InputError
from skypoint.scene import load_scene
from skypoint.scene.crs import geographic_to_utm, normalise_crs
from skypoint.scene.materials import load_materials
from tolerances import CITY_AREA_REL_TOL, CITY_BOUNDS_TOL_M

OBJ_CLASSES = ("roof", "wall", "ground")


def _load(paths, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return load_scene(paths, **kw)


def _world(scene):
    return scene.vertices + np.asarray(getattr(scene, "origin", (0.0, 0.0, 0.0)), np.float64)


def _by_obj_class(scene, mask=None):
    """Area per OBJ class: roof, wall, ground; every other class is 'other' (terrain apart)."""
    a = scene.areas if mask is None else scene.areas[mask]
    g = scene.group if mask is None else scene.group[mask]
    out: dict[str, float] = {}
    for i, name in enumerate(scene.group_names):
        key = name if name in OBJ_CLASSES or name == "terrain" else "other"
        out[key] = out.get(key, 0.0) + float(a[g == i].sum())
    return {k: v for k, v in out.items() if v > 0}


def _bounds(world, tris):
    used = world[np.unique(tris)]
    return np.stack([used.min(axis=0), used.max(axis=0)])


def _obj(name, file=None):
    sidecar = json.loads((CITIES / name / f"{name}.json").read_text())
    scene = _load(CITIES / name / (file or f"{name}.obj"))
    return scene, _world(scene) + np.asarray(sidecar["offset"]["world_minus_local"]), sidecar


def _compare(mine, mine_world, mine_mask, obj, obj_world, obj_mask=None):
    got = _by_obj_class(mine, mine_mask)
    want = _by_obj_class(obj, obj_mask)
    assert set(got) - {"terrain"} == set(want), (got, want)
    for k, v in want.items():
        assert abs(got[k] - v) <= CITY_AREA_REL_TOL * v, (k, got[k], v)
    tm = mine.triangles if mine_mask is None else mine.triangles[mine_mask]
    to = obj.triangles if obj_mask is None else obj.triangles[obj_mask]
    diff = np.abs(_bounds(mine_world, tm) - _bounds(obj_world, to)).max()
    assert diff <= CITY_BOUNDS_TOL_M, diff
    return got, want, diff


needs_cities = pytest.mark.skipif(not (CITIES / "denhaag" / "source").is_dir(), reason="no city source files")


@needs_cities
def test_denhaag_cityjson_matches_obj():
    mine = _load(CITIES / "denhaag/source/DenHaag_01.city.json.gz")
    assert mine.crs in (None, "EPSG:7415") or mine.crs == "EPSG:7415"
    world = _world(mine)
    terrain = np.array([n == "terrain" for n in mine.group_names])[mine.group]
    obj, obj_world, _ = _obj("denhaag")
    _compare(mine, world, ~terrain, obj, obj_world)
    tin, tin_world, _ = _obj("denhaag", "denhaag_terrain.obj")
    got = float(mine.areas[terrain].sum())
    assert abs(got - tin.areas.sum()) <= CITY_AREA_REL_TOL * tin.areas.sum()
    assert np.abs(_bounds(world, mine.triangles[terrain]) - _bounds(tin_world, tin.triangles)).max() <= CITY_BOUNDS_TOL_M


@needs_cities
@pytest.mark.parametrize("file", ["3-20-DELFSHAVEN.city.json.gz", "3-20-DELFSHAVEN.city.jsonl.gz"])
def test_rotterdam_cityjson_and_seq_match_obj(file):
    mine = _load(CITIES / "rotterdam/source" / file)
    obj, obj_world, _ = _obj("rotterdam")
    _compare(mine, _world(mine), None, obj, obj_world)


@needs_cities
def test_ingolstadt_citygml_matches_obj():
    """The 10 buildings here against the OBJ's triangles among their vertices
    (the OBJ holds all 53), class by class."""
    files = sorted((CITIES / "ingolstadt/source").glob("*.xml.gz"))
    assert len(files) == 10
    mine = _load(files)
    world = _world(mine)
    obj, obj_world, _ = _obj("ingolstadt")
    keys = {tuple(k) for k in np.round(world[np.unique(mine.triangles)] * 1000).astype(np.int64)}
    okey = np.round(obj_world * 1000).astype(np.int64)
    inside = np.array([tuple(k) in keys for k in okey])
    obj_mask = inside[obj.triangles].all(axis=1)
    _compare(mine, world, None, obj, obj_world, obj_mask)
    names = set(mine.group_names)
    assert {"window", "door", "installation", "roof", "wall", "ground"} <= names


def test_crs_forms():
    assert normalise_crs("EPSG:28992") == "EPSG:28992"
    assert normalise_crs(28992) == "EPSG:28992"
    assert normalise_crs("urn:ogc:def:crs:EPSG::28992") == "EPSG:28992"
    assert normalise_crs("https://www.opengis.net/def/crs/EPSG/0/7415") == "EPSG:7415"
    assert normalise_crs("http://www.opengis.net/def/crs/EPSG/0/28992") == "EPSG:28992"
    assert normalise_crs("urn:ogc:def:crs,crs:EPSG::28992,crs:EPSG::5709") in ("EPSG:7415", "EPSG:28992")
    assert normalise_crs("urn:adv:crs:ETRS89_UTM32*DE_DHHN2016_NH") == "EPSG:25832"
    assert normalise_crs("urn:adv:crs:DE_DHDN_3GK4*DE_DHN92_NH") == "EPSG:31468"
    assert normalise_crs("urn:adv:crs:DE_DHDN_3GK3*DE_DHHN92_NH") == "EPSG:31467"
    assert normalise_crs("urn:adv:crs:ETRS89_UTM33") == "EPSG:25833"
    assert normalise_crs(None) is None and normalise_crs("") is None
    for bad in ("EPSG:999999", "urn:adv:crs:NOWHERE*X", "not a crs at all"):
        with pytest.raises(InputError, match="unknown CRS"):
            normalise_crs(bad, "x.gml")


def test_geographic_to_utm_against_pyproj():
    from pyproj import Transformer

    lat, lon = 35.6795, 139.7186          # EPSG:6697 axis order: latitude, longitude
    v, crs = geographic_to_utm(np.array([[lat, lon, 40.0]]), "EPSG:6697")
    assert crs == "EPSG:32654"
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32654", always_xy=True).transform(lon, lat)
    assert np.allclose(v[0, :2], [e, n], atol=0.01) and v[0, 2] == 40.0


@needs_cities
def test_tokyo_geographic_is_projected_and_said():
    with pytest.warns(UserWarning, match="geographic.*EPSG:32654"):
        from skypoint.scene.citygml import read_citygml

        scene = read_citygml(CITIES / "tokyo/source/53394517_bldg_6697_2_op_CityGML2.gml.gz")
    assert scene.crs == "EPSG:32654"
    size = scene.bounds[1] - scene.bounds[0]
    assert 50 < size[0] < 300 and 20 < size[1] < 300 and size[2] < 100


def test_materials_override_and_bad_value(tmp_path):
    good = tmp_path / "m.toml"
    good.write_text("[classes]\nroof = [0.1, 0.2, 0.3]\n")
    assert load_materials(good) == {"roof": (0.1, 0.2, 0.3)}
    bad = tmp_path / "bad.toml"
    bad.write_text("[classes]\nwall = [0.1, 2.0, 0.3]\n")
    with pytest.raises(InputError, match=r"bad\.toml:2: \[classes\] wall"):
        load_materials(bad)
    # a white that reflects all its light: the bounces between surfaces would not converge
    white = tmp_path / "white.toml"
    white.write_text("# albedos\n[classes]\nroof = [0.2, 0.2, 0.2]\n  wall = [1.0, 1.0, 1.0]\n")
    with pytest.raises(InputError, match=r"white\.toml:4: \[classes\] wall = \[1\.0, 1\.0, 1\.0\]: an albedo is "
                                         r"three numbers in \[0, 1\) \(linear RGB; at 1 or more the light bouncing "
                                         r"between surfaces would not converge\)"):
        load_materials(white)
    from helpers.cityfiles import write_cityjson

    scene = _load(write_cityjson(tmp_path / "a.city.json"), materials=good)
    roof = scene.group_names.index("roof")
    assert np.allclose(scene.albedo[scene.group == roof], (0.1, 0.2, 0.3))
    wall = scene.group_names.index("wall")
    assert not np.allclose(scene.albedo[scene.group == wall], (0.1, 0.2, 0.3))


def test_lod_choice_and_holes(tmp_path):
    from helpers.cityfiles import write_cityjson

    p = write_cityjson(tmp_path / "two.city.json", lods=("1", "2"))
    with pytest.warns(UserWarning, match="highest LoD: 2"):
        load_scene(p)
    with pytest.warns(UserWarning, match="LoD 1 as asked"):
        s1 = load_scene(p, lod="1")
    assert s1.n_triangles > 0
    # a wall with a window hole: area = outer - hole, normals face the source's way (+y here)
    hole = write_cityjson(tmp_path / "hole.city.json", hole=True)
    s = _load(hole)
    wall = s.group_names.index("wall")
    assert abs(s.areas[s.group == wall].sum() - (10 * 5 - 2 * 1)) < 1e-9
    assert np.all(s.face_normals[s.group == wall] @ np.array([0.0, -1.0, 0.0]) > 0.999)
