"""A coloured point database of any size, synthesised in seconds (for the
streaming tests and bench/scale.py): acquisition by `preprocess` is far too
slow for tens of millions of points on a small machine, so the points are
drawn on the scene's triangles near the path instead, area-weighted, each
given to the frame whose eye is nearest (a chunk per frame, as preprocess
makes them), coloured as points_synthetic colours them (albedo under an
unshadowed sky). The layout, codecs, bounds and colourings are the real
writer's (PointDatabase.add_frame, write_colours).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skypoint.camera.path import CameraPath
from skypoint.db.codec import encode_octahedral
from skypoint.scene import Scene

#: Points written per transaction of colours (the real colouring's batches are of this order).
COLOUR_BATCH = 8


def _sample_triangles(scene: Scene, tri: np.ndarray, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(n,) triangle index and (n, 3) float64 uniform points on them, area-weighted."""
    area = scene.areas[tri]
    pick = tri[np.searchsorted(np.cumsum(area) / area.sum(), rng.random(n))]
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1.0
    u, v = np.where(flip, 1.0 - u, u), np.where(flip, 1.0 - v, v)
    c = scene.vertices[scene.triangles[pick]]
    return pick, c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])


def _spread(dist: np.ndarray, near_m: float | None) -> np.ndarray:
    """The area a point stands for, in units of a point within near_m: (d / near_m)^2 beyond it."""
    if near_m is None:
        return np.ones(len(dist))
    return np.maximum(1.0, (np.asarray(dist, np.float64) / near_m) ** 2)


def write_synthetic_database(out: str | Path, scene: Scene, path: CameraPath, sky_toml: str, n_points: int,
                             reach_m: float = 150.0, seed: int = 0, block: int = 2_000_000,
                             frames: range | None = None, near_m: float | None = None) -> int:
    """Write database `out` (must not exist) of n_points points on the
    triangles within reach_m of the path's eyes, with one complete colouring
    under the sky sky_toml; returns the points written. near_m: the density
    falls as 1 / distance^2 from the nearest eye beyond near_m, as pixels'
    footprints grow in an acquisition (None: uniform), each point's
    footprint the area it stands for. `block` points are drawn at a time
    (memory stays a few hundred MB whatever n_points); frames: only these
    frames' chunks (the rest as if not acquired yet)."""
    import tomllib

    from scipy.spatial import cKDTree

    from skypoint.db import open_database
    from skypoint.sky import sky_from_dict
    from skypoint.testing.points_synthetic import triangle_colours

    out = Path(out)
    if out.exists():
        raise FileExistsError(out)
    rng = np.random.default_rng(seed)
    sky = sky_from_dict(tomllib.loads(sky_toml))
    tri_rgb, tri_lux = triangle_colours(scene, sky)
    e_sky = (sky.horizontal_illuminance * (1.0 + scene.face_normals[:, 2]) / 2.0).astype(np.float32)
    eyes = np.asarray(path.eyes, np.float64)
    tree = cKDTree(eyes)
    centroid = scene.corners.mean(axis=1)
    near = np.nonzero(tree.query(centroid, distance_upper_bound=reach_m)[0] < np.inf)[0]
    if not len(near):
        raise ValueError("no triangle within reach of the path")
    total_area = float(scene.areas[near].sum())
    frames = range(path.n_frames) if frames is None else frames
    # draw blocks until n_points are kept, each frame's points (position, triangle, distance) kept till the end
    parts: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {k: [] for k in range(path.n_frames)}
    kept, weight = 0, 0.0
    while kept < n_points:
        tri, p = _sample_triangles(scene, near, block, rng)
        dist, k = tree.query(p)
        if near_m is not None:  # keep with probability (near_m / d)^2 beyond near_m
            keep = rng.random(block) < np.minimum(1.0, (near_m / np.maximum(dist, 1e-6)) ** 2)
            tri, p, dist, k = tri[keep], p[keep], dist[keep], k[keep]
        m = min(len(k), n_points - kept)
        tri, p, dist, k = tri[:m], p[:m], dist[:m], k[:m]
        kept += m
        weight += float(np.sum(_spread(dist, near_m)))
        order = np.argsort(k, kind="stable")
        k, tri, p, dist = k[order], tri[order].astype(np.int32), p[order].astype(np.float32), dist[order]
        cut = np.searchsorted(k, np.arange(path.n_frames + 1))
        for f in range(path.n_frames):
            if cut[f + 1] > cut[f]:
                parts[f].append((p[cut[f]:cut[f + 1]], tri[cut[f]:cut[f + 1]], dist[cut[f]:cut[f + 1]]))
    footprint = total_area / max(weight, 1e-9)  # m^2 per unit of _spread: the footprints sum to the area
    written = 0
    with open_database(out, mode="w") as db:
        db._conn.execute("PRAGMA synchronous = OFF")  # a synthetic file: no power-loss safety needed
        db.initialise("synthetic:" + scene.fingerprint(), path.fingerprint(), path.to_json())
        cid = db.begin_colouring("synthetic", "synthetic", False, None, 1, None, sky_toml, "synthetic")
        pending: dict[int, dict[str, np.ndarray]] = {}
        for f in frames:
            if not parts[f]:
                db.add_frame(f, {"position": np.zeros((0, 3), np.float32)}, 0.0)
                continue
            pos = np.concatenate([q[0] for q in parts[f]])
            tri = np.concatenate([q[1] for q in parts[f]])
            foot = (footprint * _spread(np.concatenate([q[2] for q in parts[f]]), near_m)).astype(np.float32)
            parts[f] = []
            normal = scene.face_normals[tri]
            ray = pos.astype(np.float64) - eyes[f]
            dist = np.linalg.norm(ray, axis=1)
            cos = np.abs(np.sum(ray / np.maximum(dist, 1e-9)[:, None] * normal, axis=1))
            n = db.add_frame(f, {"position": pos, "normal_oct": encode_octahedral(normal),
                                 "albedo": scene.albedo[tri].astype(np.float32), "triangle": tri.astype(np.int32),
                                 "footprint": foot,
                                 "nearest_distance": dist.astype(np.float32), "cos_view": cos.astype(np.float16)},
                             0.0)
            written += n
            chunk = int(db._one("SELECT id FROM chunks WHERE frame = ?", (f,)))
            pending[chunk] = {"sky_lux": e_sky[tri], "sun_lux": (tri_lux[tri] - e_sky[tri]).astype(np.float32),
                              "rgb": tri_rgb[tri], "elements_used": np.ones(len(tri), np.int32)}
            if len(pending) >= COLOUR_BATCH:
                db.write_colours(cid, pending)
                pending = {}
        if pending:
            db.write_colours(cid, pending)
        db.complete_colouring(cid)
    return written
