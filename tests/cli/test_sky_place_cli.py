"""The sun from the model's place through the command line: `skypoint sky
--scene`, and the one-line errors of preprocess, illuminance and render when a
[sun] time has no latitude/longitude and the scene no CRS (an OBJ has none)."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skypoint.cli.main import main

from helpers import REPO

TRIANGLE = "v 0 5 -1\nv 1 5 -1\nv 0 5 1\nf 1 2 3\n"
PATH = {"resolution": [16, 12], "fov_y": 60, "near": 0.1, "far": 100, "fps": 10,
        "cameras": [{"eye": [0, 0, 0], "target": [0, 1, 0]}]}
SKY = """[sky]
type = 12
horizontal_illuminance = 20000.0

[sun]
time = 2024-06-21T14:30:00+02:00
direct_normal_illuminance = 80000.0
"""
TIME_LINE = 6


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, timeout=300)


def one_line(res: subprocess.CompletedProcess) -> str:
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and lines[0].startswith("skypoint: error: "), res.stderr
    return lines[0]


def files(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "s.obj").write_text(TRIANGLE)
    (tmp_path / "sky.toml").write_text(SKY)
    (tmp_path / "path.json").write_text(json.dumps(PATH))
    np.savez(tmp_path / "pts.npz", points=np.zeros((1, 3)), normals=np.array([[0.0, 0.0, 1.0]]))
    return {k: str(tmp_path / v) for k, v in
            {"scene": "s.obj", "sky": "sky.toml", "path": "path.json", "points": "pts.npz"}.items()}


def test_sky_without_place_or_scene(tmp_path):
    f = files(tmp_path)
    msg = one_line(run("sky", f["sky"]))
    assert msg == (f"skypoint: error: {f['sky']}:{TIME_LINE}: [sun] time has no latitude/longitude and there is "
                   "no scene to take it from: add latitude and longitude to [sun]")


def test_sky_with_a_scene_without_crs(tmp_path):
    f = files(tmp_path)
    msg = one_line(run("sky", f["sky"], "--scene", f["scene"]))
    assert msg == (f"skypoint: error: {f['sky']}:{TIME_LINE}: [sun] time has no latitude/longitude and the scene "
                   "has no CRS to take it from: add latitude and longitude to [sun]")


@pytest.mark.parametrize("command", ["preprocess", "illuminance", "render"])
def test_commands_without_crs(tmp_path, command):
    f = files(tmp_path)
    args = {"preprocess": ["--path", f["path"], "--sky", f["sky"], "--db", str(tmp_path / "out.db"), "--quiet"],
            "illuminance": ["--sky", f["sky"], "--points", f["points"], "--out", str(tmp_path / "out.npz")],
            "render": ["--sky", f["sky"], "--path", f["path"], "--frame", "0", "--out", str(tmp_path / "out.png")]}
    before = sorted(p.name for p in tmp_path.iterdir())
    msg = one_line(run(command, f["scene"], *args[command]))
    assert f"{f['sky']}:{TIME_LINE}: [sun] time has no latitude/longitude and the scene has no CRS" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == before          # nothing written


def test_sky_scene_with_crs_prints_the_place(tmp_path, capsys, monkeypatch):
    """Any Scene with a crs (here an OBJ's, given Ingolstadt's origin and UTM 32N as a CityJSON reader would)."""
    import skypoint.scene
    from skypoint.sky.place import origin_place

    f = files(tmp_path)
    real = skypoint.scene.load_scene
    origin = (678111.0, 5403701.0, 412.0)
    monkeypatch.setattr(skypoint.scene, "load_scene",
                        lambda paths, **kw: dataclasses.replace(real(paths, **kw), origin=origin, crs="EPSG:25832"))
    main(["sky", f["sky"], "--scene", f["scene"]])
    out = capsys.readouterr().out
    lat, lon, gamma = origin_place(origin, "EPSG:25832")
    line = next(x for x in out.splitlines() if x.startswith("sun place"))
    assert line.startswith(f"sun place {lat:.4f} N {lon:.4f} E (scene origin, EPSG:25832), "
                           f"grid convergence {gamma:+.4f} deg")
    # --json: stdout stays empty (the contract), the place goes to stderr
    main(["sky", f["sky"], "--scene", f["scene"], "--json", str(tmp_path / "o.json")])
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.strip().startswith("sun place ")


def test_sky_file_place_is_printed(capsys):
    main(["sky", str(REPO / "samples" / "skies" / "location_time.toml")])
    out = capsys.readouterr().out
    assert "sun place 35.6812 N 139.7671 E (sky file), no grid convergence" in out
