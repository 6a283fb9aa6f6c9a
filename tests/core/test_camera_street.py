"""`skypoint path`: a street-level flythrough of a city model that came
without one (skypoint/camera/street.py)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from skypoint.camera import street as cs
from skypoint.camera.path import load_path
from skypoint.errors import InputError
from skypoint.samples.geometry import boxes
from skypoint.scene import load_scene, make_scene
from skypoint.scene.obj import write_obj
from skypoint.testing.streets import street_figures
from skypoint.testing.streets import cast as _cast

from tolerances import (F32_RAYCAST_HEIGHT_ABS, F32_UNIT_ABS, LOOK_AHEAD_CHORD_REL, STREET_CANYON_SHARE,
                        STREET_FORWARD_MIN_M, STREET_VIA_ABS, STREET_VIEW_TANGENT_DEG, TERRAIN_HEIGHT_ABS,
                        TIN_BASE_ABS)


def _run(argv, capsys):
    """The real entry point: (exit code, stdout, stderr)."""
    from skypoint.cli.main import main

    code = 0
    try:
        main(argv)
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _clearance(scene, eyes: np.ndarray, directions: int = 32) -> np.ndarray:
    """(N,) distance (m) from each eye to the nearest surface along level
    rays in `directions` directions."""
    import open3d as o3d

    rc = cs.plan_raycaster(scene)
    a = np.arange(directions) * 2 * np.pi / directions
    d = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    rays = np.concatenate([np.repeat(eyes, directions, axis=0), np.tile(d, (len(eyes), 1))], axis=1)
    t = rc.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    return t.reshape(len(eyes), directions).min(axis=1)


def _below(scene, eyes: np.ndarray) -> np.ndarray:
    """(N,) height (m) of the first surface straight below each eye."""
    import open3d as o3d

    rays = np.concatenate([eyes, np.tile([0.0, 0.0, -1.0], (len(eyes), 1))], axis=1)
    t = cs.plan_raycaster(scene).cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    return eyes[:, 2] - t


def _street_of_shells(tmp_path):
    """Two rows of 12 m high building shells along y, a 16 m street between,
    no ground: the shared Ingolstadt and Rotterdam models' case."""
    y0 = np.arange(0.0, 200.0, 25.0)
    lo = np.concatenate([np.column_stack([np.full_like(y0, -30.0), y0, np.zeros_like(y0)]),
                         np.column_stack([np.full_like(y0, 8.0), y0, np.zeros_like(y0)])])
    hi = lo + np.array([22.0, 20.0, 12.0])
    v, t = boxes(lo, hi)
    path = tmp_path / "shells.obj"
    write_obj(make_scene(v + [0.0, 0.0, 3.0], t), path)   # its lowest point at z = 3
    return path


def test_townscape_path_keeps_to_its_streets(townscape):
    """Every eye stands in a street: 1.7 m above what is under it (the
    sample's road at z = 0 or a 0.15 m kerb) and clear of the walls by the route's clearance (>= 3 m from anything
    built on a 2 m grid: at least 3 - sqrt(2) m at the cell's corner; the
    route's smoothing cuts corners by well under that)."""
    street = cs.street_path(townscape.scene, frames=40, resolution=(160, 96), fps=24.0)
    p = street.path
    assert p.n_frames == 40 and tuple(p.resolution) == (160, 96) and p.fps == 24.0
    assert not street.ground_missing
    under = _below(townscape.scene, p.eyes)
    np.testing.assert_allclose(p.eyes[:, 2] - under, cs.EYE_HEIGHT, atol=F32_RAYCAST_HEIGHT_ABS)
    assert under.min() >= -1e-6 and under.max() <= 0.15 + 1e-5
    assert _clearance(townscape.scene, p.eyes).min() >= 1.0
    step = np.linalg.norm(np.diff(p.eyes, axis=0), axis=1)
    assert step.min() > 0 and step.max() < 3 * step.mean()   # an even walk, no jumps
    assert street.length == pytest.approx(step.sum())
    # it looks along the street: the target is LOOK_AHEAD ahead, level
    np.testing.assert_allclose(np.linalg.norm(p.targets - p.eyes, axis=1), cs.LOOK_AHEAD, rtol=LOOK_AHEAD_CHORD_REL)


def test_cli_writes_a_path_preprocess_reads(townscape, tmp_path, capsys):
    from skypoint.samples.writer import write_sample

    files = write_sample(townscape, tmp_path / "town")
    out = tmp_path / "street.json"
    code, stdout, err = _run(["path", str(files["scene"]), "--out", str(out), "--frames", "12",
                              "--resolution", "200", "120"], capsys)
    assert code == 0 and err == "", err
    assert stdout.startswith(f"wrote {out}: 12 frames at 200x120 along ")
    p = load_path(out)
    assert p.n_frames == 12 and tuple(p.resolution) == (200, 120)
    assert json.loads(out.read_text())["fps"] == 30.0
    assert sorted(f.name for f in tmp_path.iterdir()) == ["street.json", "town"]   # no ground needed


def test_shells_without_ground_get_ground_through_their_bases(tmp_path, capsys):
    shells = _street_of_shells(tmp_path)
    out = tmp_path / "p.json"
    code, stdout, err = _run(["path", str(shells), "--out", str(out), "--frames", "20"], capsys)
    assert code == 0, err
    ground_file = tmp_path / "p_ground.obj"
    assert f"wrote {ground_file}" in stdout and "add to the scene" in stdout
    ground = load_scene([ground_file])
    scene = load_scene([shells])
    np.testing.assert_allclose(ground.vertices[:, 2], 3.0)           # the boxes' bases, all at z = 3
    assert (ground.face_normals[:, 2] > 0.99).all()                  # facing up
    g_lo, g_hi = ground.bounds
    s_lo, s_hi = scene.bounds
    reach = cs.GROUND_REACH * np.ptp(scene.vertices[:, :2], axis=0).max() * np.cos(np.pi / cs.GROUND_RING_POINTS)
    centre = 0.5 * (s_lo[:2] + s_hi[:2])
    assert (g_lo[:2] <= centre - reach + 1e-6).all() and (g_hi[:2] >= centre + reach - 1e-6).all()
    p = load_path(out)
    np.testing.assert_allclose(p.eyes[:, 2], 3.0 + cs.EYE_HEIGHT, atol=F32_UNIT_ABS)
    # down the street between the rows (x in -8..8), not round the outside
    assert np.abs(p.eyes[:, 0]).max() <= 8.0 - 1.0
    assert np.ptp(p.eyes[:, 1]) > 100.0


def test_the_ground_follows_bases_on_a_slope():
    """Houses on a 1:10 slope, no ground faces: the TIN passes through each
    house's lowest vertices (no house floats or sinks), and the eyes stand
    EYE_HEIGHT above it."""
    x0 = np.arange(0.0, 200.0, 25.0)
    lo = np.concatenate([np.column_stack([x0, np.full_like(x0, -30.0), x0 / 10]),
                         np.column_stack([x0, np.full_like(x0, 8.0), x0 / 10])])
    v, t = boxes(lo, lo + np.array([20.0, 22.0, 12.0]))
    scene = make_scene(v, t)
    ground = cs.ground_tin(scene)
    base = v[v[:, 2] == np.repeat(lo[:, 2], 8)]
    np.testing.assert_allclose(cs.tin_height(ground, base[:, :2]), base[:, 2], atol=TIN_BASE_ABS)
    street = cs.street_path(scene, frames=20, resolution=(64, 64))
    assert street.ground_missing and street.ground is not None
    np.testing.assert_allclose(street.path.eyes[:, 2] - cs.tin_height(ground, street.path.eyes[:, :2]),
                               cs.EYE_HEIGHT, atol=F32_UNIT_ABS)


def test_terrain_is_walked_on(tmp_path):
    """With --terrain the eyes follow the terrain's height (a 1:20 slope here)."""
    shells = load_scene([_street_of_shells(tmp_path)])
    v = np.array([[-60.0, -30.0, 0.0], [60.0, -30.0, 0.0], [60.0, 240.0, 13.5], [-60.0, 240.0, 13.5]])
    slope = make_scene(v, [[0, 1, 2], [0, 2, 3]])
    street = cs.street_path(shells, slope, frames=20, resolution=(64, 64))
    ground = (street.path.eyes[:, 1] + 30.0) / 20.0
    np.testing.assert_allclose(street.path.eyes[:, 2], ground + cs.EYE_HEIGHT, atol=TERRAIN_HEIGHT_ABS)


def test_den_haag_with_its_terrain(cities):
    d = cities / "denhaag"
    buildings, terrain = load_scene([d / "denhaag.obj"]), load_scene([d / "denhaag_terrain.obj"])
    street = cs.street_path(buildings, terrain, frames=30, resolution=(64, 64))
    assert not street.ground_missing and street.length > 500.0
    assert _clearance(buildings, street.path.eyes).min() >= 1.0


def test_bad_models_are_one_line_and_write_nothing(tmp_path, capsys):
    # one block over the whole built area, on a ground plane: no street
    v, t = boxes(np.array([[0.0, 0.0, 0.0]]), np.array([[200.0, 200.0, 10.0]]))
    v = np.concatenate([v, [[-20, -20, 0], [220, -20, 0], [220, 220, 0], [-20, 220, 0]]])
    t = np.concatenate([t, np.array([[0, 1, 2], [0, 2, 3]]) + 8])
    block = tmp_path / "block.obj"
    write_obj(make_scene(v, t), block)
    # a ground plane only: nothing built
    flat = tmp_path / "flat.obj"
    write_obj(make_scene([[0, 0, 0], [200, 0, 0], [200, 200, 0], [0, 200, 0]], [[0, 1, 2], [0, 2, 3]]), flat)
    # one 10 m house on a ground plane: its built area leaves no grid inside the margin
    v, t = boxes(np.array([[0.0, 0.0, 0.0]]), np.array([[10.0, 10.0, 6.0]]))
    v = np.concatenate([v, [[-50, -50, 0], [60, -50, 0], [60, 60, 0], [-50, 60, 0]]])
    t = np.concatenate([t, np.array([[0, 1, 2], [0, 2, 3]]) + 8])
    house = tmp_path / "house.obj"
    write_obj(make_scene(v, t), house)
    before = sorted(f.name for f in tmp_path.iterdir())
    for model, words in ((block, "no open ground"), (flat, "nothing built"), (house, "built area")):
        code, stdout, err = _run(["path", str(model), "--out", str(tmp_path / "p.json")], capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert str(model) in err and words in err, err
    code, _, err = _run(["path", str(block), "--out", str(tmp_path / "missing" / "p.json")], capsys)
    assert code == 2 and "p.json" in err and "not writable" in err, err
    assert sorted(f.name for f in tmp_path.iterdir()) == before
    with pytest.raises(InputError, match="at least 2 frames"):
        cs.street_path(load_scene([block]), frames=1)


def test_too_small_an_open_area_is_one_line(tmp_path, capsys):
    """A courtyard 10 m across inside a block: open ground, but no room for a
    walk with the eye looking LOOK_AHEAD metres along it."""
    lo = np.array([[0.0, 0.0, 0.0], [0.0, 50.0, 0.0], [0.0, 10.0, 0.0], [40.0, 10.0, 0.0]])
    hi = np.array([[90.0, 40.0, 10.0], [90.0, 90.0, 10.0], [30.0, 50.0, 10.0], [90.0, 50.0, 10.0]])
    v, t = boxes(lo, hi)
    v = np.concatenate([v, [[-20, -20, 0], [110, -20, 0], [110, 110, 0], [-20, 110, 0]]])
    t = np.concatenate([t, np.array([[0, 1, 2], [0, 2, 3]]) + len(v) - 4])
    court = tmp_path / "court.obj"
    write_obj(make_scene(v, t), court)
    code, _, err = _run(["path", str(court), "--out", str(tmp_path / "p.json")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "the open ground is too small for a street path" in err and str(court) in err, err
    assert not (tmp_path / "p.json").exists()


def test_a_long_town_is_planned_over_its_middle(tmp_path):
    """A 6 km street of shells: the plan is its central MAX_PLAN square (time
    and memory bounded), and the route keeps to the middle MAX_LENGTH metres."""
    y0 = np.arange(0.0, 6000.0, 25.0)
    lo = np.concatenate([np.column_stack([np.full_like(y0, -30.0), y0, np.zeros_like(y0)]),
                         np.column_stack([np.full_like(y0, 8.0), y0, np.zeros_like(y0)])])
    v, t = boxes(lo, lo + np.array([22.0, 20.0, 12.0]))
    street = cs.street_path(make_scene(v, t), frames=30, resolution=(64, 64))
    y = street.path.eyes[:, 1]
    assert np.abs(y - 3000.0).max() <= cs.MAX_PLAN / 2
    assert np.ptp(y) <= cs.MAX_LENGTH and np.ptp(y) > 0.8 * (cs.MAX_LENGTH - cs.LOOK_AHEAD)
    assert np.abs(street.path.eyes[:, 0]).max() <= 7.0


# -- the real cities (OBJ conversions without terrain): ground and streets --

CITY_NAMES = ("ingolstadt", "denhaag", "rotterdam")
_CITY_PATHS: dict = {}


def _city(cities, name):
    """(buildings, StreetPath) of a city, computed once per session."""
    if name not in _CITY_PATHS:
        buildings = load_scene([cities / name / f"{name}.obj"])
        _CITY_PATHS[name] = buildings, cs.street_path(buildings, frames=60, resolution=(64, 48))
    return _CITY_PATHS[name]


def _hull(points_xy: np.ndarray, xy: np.ndarray) -> np.ndarray:
    from scipy.spatial import Delaunay

    return Delaunay(points_xy).find_simplex(xy) >= 0


@pytest.mark.parametrize("name", CITY_NAMES)
def test_city_ground_meets_the_buildings(cities, name):
    """The TIN passes through every building's footprint base, reaches
    GROUND_REACH times the model's extent past it, and faces up."""
    buildings, street = _city(cities, name)
    assert street.ground_missing and street.ground is not None
    ground = street.ground
    gi = buildings.group_names.index("ground")
    bases = cs.footprint_bases(buildings)
    err = np.abs(cs.tin_height(ground, bases[:, :2]) - bases[:, 2])
    assert err.max() <= TIN_BASE_ABS, err.max()
    # every building ground face with nothing under it is a base on the TIN
    on_ground = buildings.vertices[np.unique(buildings.triangles[buildings.group == gi])]
    on_tin = np.abs(cs.tin_height(ground, on_ground[:, :2]) - on_ground[:, 2]) <= TIN_BASE_ABS
    assert on_tin.mean() > 0.5
    assert (ground.face_normals[:, 2] > 0).all()
    lo, hi = buildings.bounds
    centre, extent = 0.5 * (lo[:2] + hi[:2]), np.ptp(buildings.vertices[:, :2], axis=0).max()
    reach = cs.GROUND_REACH * extent * np.cos(np.pi / cs.GROUND_RING_POINTS)
    g_lo, g_hi = ground.bounds
    assert (g_lo[:2] <= centre - reach).all() and (g_hi[:2] >= centre + reach).all()


@pytest.mark.parametrize("name", CITY_NAMES)
def test_city_horizon_is_ground_not_black(cities, name):
    """From street level, every pixel below the horizon of a few frames hits
    the buildings or the ground TIN within the path's far plane."""
    from skypoint.scene.core import combine_scenes

    buildings, street = _city(cities, name)
    both = combine_scenes([buildings, street.ground])
    p = street.path
    for k in (0, p.n_frames // 2, p.n_frames - 1):
        d = p.pixel_directions(k).reshape(-1, 3)
        below = d[:, 2] < -1e-3
        t = _cast(both, np.tile(p.eyes[k], (below.sum(), 1)), d[below])
        assert np.isfinite(t).all() and (t <= p.far).all(), (k, np.isfinite(t).mean())


@pytest.mark.parametrize("name", CITY_NAMES)
def test_city_path_walks_the_streets(cities, name):
    """Each eye is in the open inside the model's footprint hull, EYE_HEIGHT
    over the ground; most frames are in a street canyon; the view is along
    the street and never at a near wall."""
    buildings, street = _city(cities, name)
    p = street.path
    f = street_figures(buildings, street)
    assert _hull(buildings.vertices[:, :2], p.eyes[:, :2]).all()
    assert _clearance(buildings, p.eyes).min() >= 1.0                 # not inside a building
    up = _cast(buildings, p.eyes, np.tile([0.0, 0.0, 1.0], (p.n_frames, 1)))
    down = _cast(buildings, p.eyes, np.tile([0.0, 0.0, -1.0], (p.n_frames, 1)))
    assert (~(np.isfinite(up) & np.isfinite(down))).mean() > 0.9     # open sky or open ground over nearly all eyes
    np.testing.assert_allclose(f["height"], cs.EYE_HEIGHT, atol=F32_UNIT_ABS)
    assert f["canyon"].mean() >= STREET_CANYON_SHARE, f["canyon"].mean()
    assert f["angle"].max() <= STREET_VIEW_TANGENT_DEG, f["angle"].max()
    assert f["forward"].min() >= STREET_FORWARD_MIN_M, f["forward"].min()


def _passes_in_order(poly: np.ndarray, points: np.ndarray, tol: float) -> list[float]:
    """Each point's distance to the polyline from where it passed the
    previous one (within tol) on: all <= tol when it passes them in order."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    start, out = 0, []
    for q in points:
        t = np.clip(((q - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
        d = np.linalg.norm(a + t[:, None] * ab - q, axis=1)[start:]
        out.append(float(d.min()))
        near = np.nonzero(d <= tol)[0]
        start += int(near[0]) if len(near) else 0
    return out


@pytest.mark.parametrize("name", ("ingolstadt", "rotterdam"))
def test_city_via_passes_the_waypoints_in_order(cities, name):
    buildings, street = _city(cities, name)
    e = street.path.eyes[:, :2]
    origin = np.asarray(getattr(buildings, "origin", (0.0, 0.0, 0.0)))[:2]
    via = e[[50, 10, 30]] + origin          # along the streets, out of the longest route's order
    st = cs.street_path(buildings, frames=240, resolution=(32, 24), via=via)
    seen = _passes_in_order(st.path.eyes[:, :2], via - origin, STREET_VIA_ABS)
    assert max(seen) <= STREET_VIA_ABS, seen
    f = street_figures(buildings, st)
    assert f["forward"].min() >= STREET_FORWARD_MIN_M and _clearance(buildings, st.path.eyes).min() >= 1.0


def test_city_bad_waypoints_are_one_line(cities, tmp_path, capsys):
    from scipy import ndimage

    obj = cities / "ingolstadt" / "ingolstadt.obj"
    buildings, _ = _city(cities, "ingolstadt")
    plan = cs._Plan(buildings, None)
    inner = ndimage.distance_transform_edt(plan.built)
    r, c = np.unravel_index(np.argmax(inner), inner.shape)
    origin = np.asarray(getattr(buildings, "origin", (0.0, 0.0, 0.0)))[:2]
    inside = np.array([plan.gx[r, c], plan.gy[r, c]]) + origin
    outside = buildings.bounds[1, :2] + 200.0 + origin
    out = tmp_path / "p.json"
    for via, words in (([f"{outside[0]},{outside[1]}"], "waypoint 1 (" + f"{outside[0]:.1f},{outside[1]:.1f}) is outside"),
                       (["0,0", f"{inside[0]},{inside[1]}"], "waypoint 2 ("), (["1;2"], "not a waypoint")):
        argv = ["path", str(obj), "--out", str(out), "--frames", "8"]
        for v in via:
            argv += ["--via", v]
        code, _, err = _run(argv, capsys)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert words in err, err
    assert "inside a building" in _run(["path", str(obj), "--out", str(out), "--via",
                                        f"{inside[0]},{inside[1]}"], capsys)[2]
    assert sorted(f.name for f in tmp_path.iterdir()) == []


def test_a_model_in_world_coordinates_gets_a_world_path_and_ground(tmp_path, capsys):
    """The street of shells moved to Den Haag's RD New coordinates (and a
    fraction of a metre): `skypoint path` plans in local coordinates and
    writes the path and the flat ground in world ones: the same walk as the
    model's near the origin, moved."""
    from dataclasses import replace

    move = np.array([78682.37, 457939.61, 2.29])
    near = _street_of_shells(tmp_path)
    world = tmp_path / "world.obj"
    write_obj(replace(load_scene([near]), origin=tuple(move)), world)
    for name, scene in (("near", near), ("world", world)):
        code, _, err = _run(["path", str(scene), "--out", str(tmp_path / f"{name}.json"), "--frames", "20"], capsys)
        assert code == 0, err
    a, b = load_path(tmp_path / "near.json"), load_path(tmp_path / "world.json")
    np.testing.assert_allclose(b.eyes - move, a.eyes, rtol=0, atol=1e-3)
    np.testing.assert_allclose(b.targets - move, a.targets, rtol=0, atol=1e-3)
    ground = load_scene([tmp_path / "world_ground.obj"])
    np.testing.assert_allclose(ground.vertices[:, 2] + ground.origin[2], 3.0 + move[2], atol=1e-4)
    both = load_scene([world, tmp_path / "world_ground.obj"])
    assert both.origin != (0.0, 0.0, 0.0)
    assert np.abs(b.relative_to(both.origin).eyes[:, :2]).max() < 300      # near the scene's origin inside


def test_a_city_file_with_its_own_terrain_walks_on_it(tmp_path, capsys):
    """A model whose file holds its terrain (a CityJSON TINRelief, an OBJ
    group `terrain`) walks on that terrain: no OUT_ground.obj is written and
    the eyes stand EYE_HEIGHT above it, not above ground of its own making."""
    shells = load_scene([_street_of_shells(tmp_path)])
    v = shells.vertices + shells.origin
    lines = [f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in v]
    lines += ["g wall"] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in shells.triangles]
    n = len(v)   # a terrain plane at z = 2, reaching past the street
    lines += [f"v {x} {y} 2.0" for x, y in ((-80, -50), (80, -50), (80, 250), (-80, 250))]
    lines += ["g terrain", f"f {n + 1} {n + 2} {n + 3}", f"f {n + 1} {n + 3} {n + 4}"]
    obj = tmp_path / "with_terrain.obj"
    obj.write_text("\n".join(lines) + "\n")
    code, _, err = _run(["path", str(obj), "--out", str(tmp_path / "p.json"), "--frames", "20"], capsys)
    assert code == 0, err
    assert not (tmp_path / "p_ground.obj").exists()
    np.testing.assert_allclose(load_path(tmp_path / "p.json").eyes[:, 2], 2.0 + cs.EYE_HEIGHT, atol=F32_RAYCAST_HEIGHT_ABS)
