"""The same model in world and in local coordinates (issue 21): the townscape
as it is and moved to Den Haag's RD New coordinates, its camera path with it,
preprocessed and exported: the same points (count, positions after the
origin) and the same frames; the world one's LAS in place.

Two moves: by Den Haag's sidecar offset (the loader picks that very origin, as
for the cities' own OBJ conversions: the local coordinates come out as the
model's own), and by a fraction of a metre more (another origin: float32
rounds the local coordinates differently). The per-point sampling pattern is
keyed on the position on the model (skypoint.light.sampling.point_hash, from
the model's corner), so the first move gives the local run's very frames and
the second the same visibility samples; its frames are compared colouring
every element (--no-lod): LOD's pooled residual also draws on the points'
neighbours, and a point more or less (float32 moves a coverage decision)
shifts those windows, which is the residual's own sampling noise."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from helpers import skypoint

#: Den Haag's sidecar offset (world = local + offset), RD New metres.
DEN_HAAG = (78682.0, 457939.0, 2.0)
#: The same and a fraction of a metre more: the origin the loader picks is not the move.
DEN_HAAG_AND_A_BIT = (78682.37, 457939.61, 2.29)
#: Points acquired in world and in local coordinates: counts within 0.5 %
#: (float32 rounding differs at two origins, moving a few coverage decisions).
COUNT_REL = 0.005
#: Positions after the origin: within 1 mm (the scene's own vertices are 0.1 mm decimals).
POSITION_ABS_M = 0.001
#: Exported frames: mean |difference| of 8-bit values, in 1/255.
FRAME_MEAN_ABS = 0.5

pytestmark = pytest.mark.gl


def _run(files, root, name):
    db = root / f"{name}.db"
    r = skypoint("preprocess", str(files["scene"]), "--path", str(files["path"]), "--sky", str(files["sky"]),
                 "--db", str(db), "--elements", "32", "--quiet")
    assert r.returncode == 0, r.stderr
    for suffix in (".npz", ".las"):
        r = skypoint("points", str(db), "--out", str(root / f"{name}{suffix}"))
        assert r.returncode == 0, r.stderr
    return db


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from skypoint.samples.townscape import townscape_sample
    from skypoint.samples.writer import write_sample

    root = tmp_path_factory.mktemp("wvl")
    s = townscape_sample()
    p = replace(s.path, eyes=s.path.eyes[:24:6], targets=s.path.targets[:24:6], resolution=(128, 80))
    dbs = {"local": _run(write_sample(replace(s, path=p), root / "local"), root, "local")}
    for name, move in (("world", DEN_HAAG), ("world_bit", DEN_HAAG_AND_A_BIT)):
        files = write_sample(replace(s, scene=replace(s.scene, origin=move), path=p.to_world(move)), root / name)
        dbs[name] = _run(files, root, name)
    for name in ("local", "world"):
        r = skypoint("export", str(dbs[name]), "--out", str(root / f"{name}_frames"), "--format", "png", "--quiet")
        assert r.returncode == 0, r.stderr
    for name in ("local", "world_bit"):   # a second colouring of every element (the latest: what export shows)
        files = root / name
        r = skypoint("preprocess", str(files / "scene.obj"), "--path", str(files / "path.json"), "--sky",
                     str(files / "sky.toml"), "--db", str(dbs[name]), "--elements", "32", "--no-lod", "--quiet")
        assert r.returncode == 0, r.stderr
        r = skypoint("export", str(dbs[name]), "--out", str(root / f"{name}_nolod_frames"), "--format", "png",
                     "--quiet")
        assert r.returncode == 0, r.stderr
    return root, dbs


def _info(db):
    return json.loads(skypoint("info", str(db), "--json").stdout)


def test_the_world_databases_keep_their_origins(runs):
    root, dbs = runs
    assert _info(dbs["local"])["origin"] == [0.0, 0.0, 0.0]
    assert _info(dbs["world"])["origin"] == list(DEN_HAAG) and _info(dbs["world"])["crs"] is None
    bit = _info(dbs["world_bit"])["origin"]
    assert bit != list(DEN_HAAG_AND_A_BIT) and bit == [float(round(x)) for x in bit]


@pytest.mark.parametrize("name, move", [("world", DEN_HAAG), ("world_bit", DEN_HAAG_AND_A_BIT)])
def test_the_same_points_in_world_and_local_coordinates(runs, name, move):
    from scipy.spatial import cKDTree

    root, _ = runs
    a, b = np.load(root / "local.npz"), np.load(root / f"{name}.npz")
    na, nb = len(a["position"]), len(b["position"])
    assert abs(nb - na) <= COUNT_REL * na, (na, nb)
    local, world = a["position"], b["position"] - np.asarray(move)
    d, _ = cKDTree(local).query(world)
    # a point acquired in one and not the other has no partner: as few as the counts allow
    assert np.count_nonzero(d > POSITION_ABS_M) <= COUNT_REL * na, np.quantile(d, [0.5, 0.99, 1.0])


def test_the_world_las_lies_in_place(runs):
    import laspy

    root, _ = runs
    for name in ("world", "world_bit"):
        las = laspy.read(root / f"{name}.las")
        xyz = np.stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)], 1)
        want = np.load(root / f"{name}.npz")["position"]
        assert np.abs(xyz - want).max() <= POSITION_ABS_M / 2 + 1e-9


def test_the_same_frames_in_world_and_local_coordinates(runs):
    from PIL import Image

    root, _ = runs
    names = sorted(p.name for p in (root / "local_frames").iterdir())
    for local, world in (("local", "world"), ("local_nolod", "world_bit_nolod")):
        assert len(names) == 4 and names == sorted(p.name for p in (root / f"{world}_frames").iterdir())
        for n in names:
            a = np.asarray(Image.open(root / f"{local}_frames" / n), np.float64)
            b = np.asarray(Image.open(root / f"{world}_frames" / n), np.float64)
            assert np.abs(a - b).mean() <= FRAME_MEAN_ABS, (world, n, np.abs(a - b).mean())
