"""A point database made without GL for the relight tests: points sampled on
the surfaces of a small street (a canyon with a block in it), one chunk per
"frame", stored as preprocess stores them, with the scene file it records."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from helpers.scenes import box, canyon, merge


def street_scene():
    """An 8 m wide, 12 m high canyon 80 m long with a 6 m block standing in it (shadows both ways)."""
    c = canyon(8.0, 12.0, 40.0)
    return merge((c.vertices, c.triangles), box((-3.0, -1.5, 0.0), (3.0, 1.5, 6.0)))


def surface_points(scene, n: int, seed: int = 0, triangles: bool = False) -> tuple[np.ndarray, ...]:
    """(positions (n, 3), unit normals (n, 3), albedo (n, 3)) sampled uniformly
    by area on the scene's triangles within 30 m of the origin (the street's
    middle); with triangles, the triangle (n,) of each as a fourth."""
    rng = np.random.default_rng(seed)
    c = scene.corners
    area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    pos, nrm, alb, tri = [], [], [], []
    while sum(len(p) for p in pos) < n:
        t = rng.choice(len(area), 4 * n, p=area / area.sum())
        u, v = rng.uniform(size=(2, 4 * n))
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        p = c[t, 0] + u[:, None] * (c[t, 1] - c[t, 0]) + v[:, None] * (c[t, 2] - c[t, 0])
        keep = np.all(np.abs(p[:, :2]) < 30.0, axis=1)
        pos.append(p[keep]), nrm.append(scene.face_normals[t[keep]]), alb.append(scene.albedo[t[keep]])
        tri.append(t[keep])
    out = (np.concatenate(pos)[:n], np.concatenate(nrm)[:n], np.concatenate(alb)[:n])
    return out + (np.concatenate(tri)[:n],) if triangles else out


def make_relight_db(folder: Path, frames: int = 6, per_frame: int = 400, meta: dict | None = None,
                    seed: int = 0) -> tuple[Path, Path]:
    """(database, scene.obj) in `folder`: frames x per_frame street points
    (meta: extra meta rows, e.g. origin and crs)."""
    from skypoint.camera.path import path_from_dict
    from skypoint.db import open_database
    from skypoint.db.codec import encode_octahedral
    from skypoint.scene import load_scene
    from skypoint.scene.obj import write_obj

    obj = folder / "street.obj"
    write_obj(street_scene(), obj)
    scene = load_scene(obj)
    pos, nrm, alb, tri = surface_points(scene, frames * per_frame, seed, triangles=True)
    path = path_from_dict({"resolution": [64, 48], "fov_y": 60.0, "near": 0.1, "far": 500.0, "fps": 24,
                           "cameras": [{"eye": [float(k), 0.0, 2.0], "target": [float(k) + 1.0, 0.0, 2.0]}
                                       for k in range(frames)]})
    db_path = folder / "street.db"
    with open_database(db_path, "w") as db:
        db.initialise(scene.fingerprint(), path.fingerprint(), path.to_json(),
                      {"scene_sources": json.dumps([str(obj)]), **(meta or {})})
        for k in range(frames):
            s = slice(k * per_frame, (k + 1) * per_frame)
            n = per_frame
            db.add_frame(k, {"position": pos[s].astype(np.float32), "normal_oct": encode_octahedral(nrm[s]),
                             "albedo": alb[s].astype(np.float32), "triangle": tri[s].astype(np.int32),
                             "footprint": np.full(n, 1e-3, np.float32),
                             "nearest_distance": np.full(n, 10.0, np.float32),
                             "cos_view": np.ones(n, np.float16)}, 0.0)
    return db_path, obj


#: A clear sky (CIE 12) whose sun is given by `time` at Den Haag's latitude and
#: longitude (the synthetic and sample databases have no CRS): str.format(time=...).
TIMED_SKY = """[sky]
type = 12
horizontal_illuminance = 16000.0

[sun]
latitude = 52.08
longitude = 4.31
time = {time}
direct_normal_illuminance = 70000.0
"""


def one_error_line(r) -> str:
    """The one `skypoint: error:` line of a failed command (asserting the exit code and that there is one)."""
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("skypoint: error:")]
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    return lines[0]
