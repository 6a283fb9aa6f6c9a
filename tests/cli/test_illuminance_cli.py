"""`skypoint illuminance`: a run, and one clear line + exit 2 for each bad input."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from skypoint.cli.main import cli, main
from skypoint.samples.boxes import boxes_sample
from skypoint.samples.writer import write_sample


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    d = tmp_path_factory.mktemp("boxes")
    write_sample(boxes_sample(300, seed=1), d)
    return d


def run(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr()


def test_illuminance_writes_the_contract_arrays(sample, tmp_path):
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 2.0, 0.0]])
    np.savez(tmp_path / "in.npz", points=pts, normals=np.tile([0, 0, 1.0], (2, 1)),
             distance=np.array([5.0, 50.0]), footprint=np.array([0.01, 0.01]), cos_view=np.array([0.5, 0.5]))
    out = tmp_path / "out.npz"
    main_args = ["illuminance", str(sample / "scene.obj"), "--sky", str(sample / "sky.toml"),
                 "--points", str(tmp_path / "in.npz"), "--out", str(out), "--backend", "raycast"]
    result = CliRunner().invoke(cli, main_args,
                                standalone_mode=False, catch_exceptions=False)
    assert result.exit_code == 0
    data = np.load(out)
    assert set(data.files) >= {"sky_lux", "sun_lux", "elements_used", "sky_rgb"}
    assert data["sky_lux"].shape == (2,) and data["sky_rgb"].shape == (2, 3)
    # the sample's sky: 15 000 lx horizontal; an open point on the ground gets at most that
    assert 0 < data["sky_lux"][0] <= 15000.0 * 1.001
    assert np.all(data["elements_used"] >= 16)


BAD = {
    "lengths": (dict(points=np.zeros((2, 3)), normals=np.tile([0, 0, 1.0], (1, 1))), "'points' has 2 rows but 'normals' has 1"),
    "zero": (dict(points=np.zeros((2, 3)), normals=np.zeros((2, 3))), "2 normals have zero length"),
    "nan": (dict(points=np.full((2, 3), np.nan), normals=np.tile([0, 0, 1.0], (2, 1))), "NaN or infinite"),
    "missing": (dict(points=np.zeros((2, 3))), "missing array(s) 'normals'"),
    "lod": (dict(points=np.zeros((2, 3)), normals=np.tile([0, 0, 1.0], (2, 1)), distance=np.ones(2)),
            "LOD needs distance, footprint, cos_view together"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_points_file(case, sample, tmp_path, capsys):
    arrays, message = BAD[case]
    np.savez(tmp_path / "in.npz", **arrays)
    out = tmp_path / "out.npz"
    code, cap = run(["illuminance", str(sample / "scene.obj"), "--sky", str(sample / "sky.toml"),
                     "--points", str(tmp_path / "in.npz"), "--out", str(out)], capsys)
    lines = cap.err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert lines[0].startswith(f"skypoint: error: {tmp_path / 'in.npz'}: ") and message in lines[0]
    assert not out.exists() and not list(tmp_path.glob(".skypoint-*"))


def test_empty_scene(tmp_path, capsys):
    (tmp_path / "empty.obj").write_text("# nothing\nv 0 0 0\n")
    (tmp_path / "sky.toml").write_text('[sky]\ntype = "uniform"\nzenith_luminance = 1000.0\n')
    np.savez(tmp_path / "in.npz", points=np.zeros((1, 3)), normals=np.array([[0, 0, 1.0]]))
    code, cap = run(["illuminance", str(tmp_path / "empty.obj"), "--sky", str(tmp_path / "sky.toml"),
                     "--points", str(tmp_path / "in.npz"), "--out", str(tmp_path / "o.npz")], capsys)
    assert code == 2 and len(cap.err.strip().splitlines()) == 1 and "empty.obj" in cap.err
    assert not (tmp_path / "o.npz").exists()


@pytest.mark.parametrize("value, message", [("bogus", "SKYPOINT_RAY_ENGINE='bogus' is not a ray engine"),
                                            ("Embre", "SKYPOINT_RAY_ENGINE='embre' is not a ray engine")])
def test_unknown_ray_engine(value, message, sample, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("SKYPOINT_RAY_ENGINE", value)
    np.savez(tmp_path / "in.npz", points=np.zeros((1, 3)), normals=np.array([[0, 0, 1.0]]))
    out = tmp_path / "o.npz"
    code, cap = run(["illuminance", str(sample / "scene.obj"), "--sky", str(sample / "sky.toml"),
                     "--points", str(tmp_path / "in.npz"), "--out", str(out), "--backend", "raycast"], capsys)
    lines = cap.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and message in lines[0]
    assert not out.exists()


def test_lod_residual_option(sample, tmp_path, capsys):
    n = 400
    pts = np.column_stack([np.linspace(-2, 2, n), np.zeros(n), np.zeros(n)])
    np.savez(tmp_path / "in.npz", points=pts, normals=np.tile([0, 0, 1.0], (n, 1)), distance=np.full(n, 20.0),
             footprint=np.full(n, 1e-4), cos_view=np.full(n, 0.5))
    args = ["illuminance", str(sample / "scene.obj"), "--sky", str(sample / "sky.toml"),
            "--points", str(tmp_path / "in.npz"), "--samples", "1"]
    outs = {}
    for residual in ("sampled", "pooled"):
        outs[residual] = tmp_path / f"{residual}.npz"
        main(args + ["--out", str(outs[residual]), "--backend", "raycast", "--lod-residual", residual])
    a, b = (np.load(outs[r]) for r in ("sampled", "pooled"))
    assert np.all(b["elements_used"] < 16) and np.all(a["elements_used"] >= 16)
    assert abs(b["sky_lux"].mean() / a["sky_lux"].mean() - 1) < 0.02
    code, cap = run(args + ["--out", str(tmp_path / "g.npz"), "--backend", "gpu", "--lod-residual", "pooled"], capsys)
    lines = cap.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "pooled LOD residual needs the raycast backend" in lines[0]
    assert not (tmp_path / "g.npz").exists()


def test_sensor_points_are_in_the_scene_s_world_coordinates(sample, tmp_path):
    """The boxes moved to Den Haag's RD New coordinates, the sensor points
    with them: the same lux as near the origin (every stratum sampled, so
    the sampling pattern does not depend on where the points lie)."""
    from dataclasses import replace

    from skypoint.scene import load_scene
    from skypoint.scene.obj import write_obj

    move = np.array([78682.0, 457939.0, 2.0])
    write_obj(replace(load_scene(sample / "scene.obj"), origin=tuple(move)), tmp_path / "world.obj")
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 2.0, 0.0], [-4.0, 7.0, 0.0]])
    lux = {}
    for name, scene, shift in (("local", sample / "scene.obj", 0.0), ("world", tmp_path / "world.obj", move)):
        np.savez(tmp_path / f"{name}.npz", points=pts + shift, normals=np.tile([0, 0, 1.0], (3, 1)))
        result = CliRunner().invoke(cli, ["illuminance", str(scene), "--sky", str(sample / "sky.toml"), "--points",
                                          str(tmp_path / f"{name}.npz"), "--out", str(tmp_path / f"{name}_out.npz"),
                                          "--backend", "raycast", "--elements", "40"],
                                    standalone_mode=False, catch_exceptions=False)
        assert result.exit_code == 0
        lux[name] = np.load(tmp_path / f"{name}_out.npz")
    # the boxes shade every point (an open one gets the sky's 15 000 lx): a point left 78 km away would not be
    assert 0 < lux["local"]["sky_lux"].min() and lux["local"]["sky_lux"].max() < 0.95 * 15000.0
    np.testing.assert_allclose(lux["world"]["sky_lux"], lux["local"]["sky_lux"], rtol=1e-3)
    np.testing.assert_allclose(lux["world"]["sun_lux"], lux["local"]["sun_lux"], rtol=1e-3, atol=1e-3)


def test_bounces_add_the_reflected_light_to_the_sensors(tmp_path):
    """The canyon's sensors under the uniform sky: --bounces 0 writes zero
    indirect_lux; one bounce adds light at every sensor (each sees lit walls
    or floor), at most what the walls and floor could reflect (rho < 0.5 of
    the sky's pi L that lights them at most)."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    canyon = repo / "samples" / "canyon"
    sky = repo / "samples" / "skies" / "uniform.toml"
    out = {}
    for b in (0, 1):
        out[b] = tmp_path / f"out{b}.npz"
        result = CliRunner().invoke(cli, ["illuminance", str(canyon / "scene.obj"), "--sky", str(sky),
                                          "--points", str(canyon / "sensors.npz"), "--out", str(out[b]),
                                          "--backend", "raycast", "--samples", "1", "--bounces", str(b)],
                                    standalone_mode=False, catch_exceptions=False)
        assert result.exit_code == 0
    zero, one = np.load(out[0]), np.load(out[1])
    assert np.all(zero["indirect_lux"] == 0)
    np.testing.assert_array_equal(zero["sky_lux"], one["sky_lux"])      # the direct light is untouched
    open_sky = np.pi * tomllib_luminance(sky)
    assert np.all(one["indirect_lux"] > 0) and np.all(one["indirect_lux"] < 0.5 * open_sky)


def tomllib_luminance(path) -> float:
    import tomllib

    return float(tomllib.loads(path.read_text())["sky"]["zenith_luminance"])


@pytest.mark.parametrize("bounces", ["-1", "9"])
def test_bounces_outside_zero_to_eight_are_one_line(sample, tmp_path, capsys, bounces):
    np.savez(tmp_path / "in.npz", points=np.zeros((1, 3)), normals=np.array([[0, 0, 1.0]]))
    code, cap = run(["illuminance", str(sample / "scene.obj"), "--sky", str(sample / "sky.toml"), "--points",
                     str(tmp_path / "in.npz"), "--out", str(tmp_path / "out.npz"), "--bounces", bounces], capsys)
    assert code == 2
    assert cap.err.strip().splitlines() == [f"skypoint: error: --bounces: bounces must be a whole number from 0 (direct light "
                                            f"only) to 8 (each bounce beyond carries under 1e-4 of the light at "
                                            f"city albedos), got {bounces}"]
    assert not (tmp_path / "out.npz").exists()
