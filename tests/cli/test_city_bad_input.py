"""Issue 21, bad city input through the CLI: one line naming the file and the
problem, a non-zero exit, nothing written."""
from __future__ import annotations

import gzip

import pytest

from helpers import skypoint
from helpers.cityfiles import CITYGML, cityjson_doc, write_cityjson


def _bad(tmp_path, path, words, *extra):
    out = tmp_path / "p.json"
    res = skypoint("path", str(path), "--out", str(out), *extra)
    assert res.returncode != 0
    errors = [line for line in res.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and "Traceback" not in res.stderr, res.stderr
    assert path.name in errors[0], errors[0]
    for w in words:
        assert w in errors[0], errors[0]
    assert not out.exists() and not list(tmp_path.glob("p*"))


def test_vertex_index_out_of_range(tmp_path):
    doc = cityjson_doc()
    doc["CityObjects"]["b1"]["geometry"][0]["boundaries"][0][0][0][0] = 99
    _bad(tmp_path, write_cityjson(tmp_path / "a.city.json", doc), ["vertex index 99 out of range"])


def test_unknown_geometry_type(tmp_path):
    doc = cityjson_doc()
    doc["CityObjects"]["b1"]["geometry"][0]["type"] = "Polyhedron"
    _bad(tmp_path, write_cityjson(tmp_path / "a.city.json", doc), ["unknown geometry type 'Polyhedron'"])


def test_unknown_crs(tmp_path):
    _bad(tmp_path, write_cityjson(tmp_path / "a.city.json", crs="urn:ogc:def:crs:EPSG::999999"), ["unknown CRS"])


def test_lod_the_file_does_not_have(tmp_path):
    _bad(tmp_path, write_cityjson(tmp_path / "a.city.json"), ["no object has LoD 3", "has LoD 2"], "--lod", "3")


def test_malformed_xml_names_its_line(tmp_path):
    p = tmp_path / "a.gml"
    lines = CITYGML.splitlines()
    k = next(i for i, line in enumerate(lines) if "</gml:Polygon>" in line)
    lines[k] = lines[k].replace("</gml:Polygon>", "</gml:Polgon>")
    p.write_text("\n".join(lines))
    _bad(tmp_path, p, [f"a.gml:{k + 1}:", "malformed XML"])


@pytest.mark.parametrize("name", ["a.city.json.gz", "a.gml.gz"])
def test_truncated_gz(tmp_path, name):
    from helpers.cityfiles import cityjson_doc as doc
    import json

    text = (json.dumps(doc()) if "json" in name else CITYGML).encode() * 3
    data = gzip.compress(text)
    p = tmp_path / name
    p.write_bytes(data[: len(data) // 2])
    _bad(tmp_path, p, ["gzip stream is truncated"])


def test_bad_materials_value(tmp_path):
    m = tmp_path / "m.toml"
    m.write_text("[classes]\nroof = [0.2, 0.2]\n")
    out = tmp_path / "p.json"
    res = skypoint("path", str(write_cityjson(tmp_path / "a.city.json")), "--out", str(out), "--materials", str(m))
    assert res.returncode != 0 and "m.toml" in res.stderr and "[classes] roof" in res.stderr, res.stderr
    assert not out.exists()


def test_small_citygml_reads(tmp_path):
    from skypoint.scene.citygml import read_citygml

    p = tmp_path / "a.gml"
    p.write_text(CITYGML)
    with pytest.warns(UserWarning, match="CityGML 2.0, EPSG:32632; each object's highest LoD: 2"):
        s = read_citygml(p)
    assert s.group_names == ("roof",) and abs(s.areas.sum() - 100) < 1e-9 and s.face_normals[0][2] > 0.999
