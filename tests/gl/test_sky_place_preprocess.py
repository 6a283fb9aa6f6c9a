"""`preprocess` with a scene that has a CRS and a sky given by time alone: it
prints the place, and the database's copy of the sky reads back (without the
scene) to the very sun it coloured with."""
from __future__ import annotations

import dataclasses
import json

import pytest

from skypoint.cli.main import main
from skypoint.db import open_database

pytestmark = pytest.mark.gl

SKY = """[sky]
type = 12
horizontal_illuminance = 20000.0

[sun]
time = 2024-06-21T14:30:00+02:00
direct_normal_illuminance = 80000.0
"""
PATH = {"resolution": [16, 12], "fov_y": 60, "near": 0.1, "far": 100, "fps": 10,
        "cameras": [{"eye": [0, 0, 0], "target": [0, 1, 0]}]}


def test_preprocess_with_crs_stores_a_standalone_sky(tmp_path, capsys, monkeypatch):
    import skypoint.scene
    from skypoint.sky import load_sky
    from skypoint.sky.place import ScenePlace

    (tmp_path / "s.obj").write_text("v 0 5 -1\nv 1 5 -1\nv 0 5 1\nf 1 2 3\n")
    (tmp_path / "sky.toml").write_text(SKY)
    (tmp_path / "path.json").write_text(json.dumps(PATH))
    origin = (78682.0, 457939.0, 2.0)
    real = skypoint.scene.load_scene
    monkeypatch.setattr(skypoint.scene, "load_scene",
                        lambda paths, **kw: dataclasses.replace(real(paths, **kw), origin=origin, crs="EPSG:7415"))
    main(["preprocess", str(tmp_path / "s.obj"), "--path", str(tmp_path / "path.json"), "--sky",
          str(tmp_path / "sky.toml"), "--db", str(tmp_path / "t.db"), "--elements", "8", "--quiet"])
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("sun place 52.") and "(scene origin, EPSG:7415)" in out
    expected = load_sky(tmp_path / "sky.toml", place=ScenePlace(origin, "EPSG:7415"))
    with open_database(tmp_path / "t.db") as db:
        stored = db.sky()
    assert stored.fingerprint() == expected.fingerprint()
    assert stored.sun.azimuth_deg == expected.sun.azimuth_deg
