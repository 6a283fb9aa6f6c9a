"""A held-out scene of random boxes for checking the visibility backends
against Radiance, and the per-point causes their errors are reported by.

The scene is the boxes sample with another seed and size (the backends were
not tuned on it); points lie on the ground between the boxes and on the
boxes' walls and roofs. Each point gets cause labels from exact rays and the
geometry (not from either backend), so an error table by cause says where a
backend is wrong, not only how much (docs/visibility.md#gpu-error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.light.raycast import offset_origins
from skypoint.light.rays import ray_caster
from skypoint.light.sampling import strata_directions
from skypoint.samples.boxes import boxes_sample
from skypoint.samples.geometry import BOX_TRIANGLES
from skypoint.scene import Scene
from skypoint.sky import make_sky, make_sun

#: Cause labels, in the order tables list them (a point may carry several).
CAUSES = ("ground", "wall", "roof", "shadow_edge", "near_geometry")

SUN = (40.0, 150.0, 75000.0)     # altitude, azimuth (deg), DNI (lux): the boxes sample's sun


def skies() -> dict:
    """{name: (sky without its sun's light, the sun)}: Radiance gets the sky only."""
    alt, az, dni = SUN
    return {"overcast": (make_sky(1, horizontal_illuminance=15000.0), None),
            "clear": (make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(alt, az, 0.0)),
                      make_sun(alt, az, dni))}


@dataclass(frozen=True)
class HeldOut:
    """scene, points (N, 3), normals (N, 3) and each point's cause labels {name: (N,) bool}."""

    scene: Scene
    points: np.ndarray
    normals: np.ndarray
    causes: dict[str, np.ndarray]


def heldout_scene(n_boxes: int = 600, seed: int = 25) -> Scene:
    """The boxes sample's layout with `n_boxes` boxes and another seed."""
    blocks = int(np.ceil(np.sqrt(n_boxes / 8)))          # boxes_sample's 8 boxes per block
    cells = blocks + 2
    return boxes_sample(n_boxes * BOX_TRIANGLES + 2 * cells * cells, seed=seed).scene


def surface_points(scene: Scene, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Up to n points, half on the ground inside the boxes' plan extent, half
    area-weighted on the boxes' walls and roofs (no bottom faces); ground
    points inside a box's footprint (seeing no sky) are dropped by the caller."""
    nrm = scene.face_normals
    centre = scene.corners.mean(axis=1)
    box = centre[:, 2] > 1e-6
    lo, hi = scene.corners[box].reshape(-1, 3).min(axis=0), scene.corners[box].reshape(-1, 3).max(axis=0)
    faces = np.flatnonzero(box & (nrm[:, 2] > -0.5))
    tri = rng.choice(faces, n - n // 2, p=scene.areas[faces] / scene.areas[faces].sum())
    u, v = rng.uniform(size=(2, len(tri)))
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    c = scene.corners[tri]
    on_boxes = c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])
    g = np.column_stack([rng.uniform(lo[0], hi[0], n // 2), rng.uniform(lo[1], hi[1], n // 2), np.zeros(n // 2)])
    pts = np.vstack([g, on_boxes])
    normals = np.vstack([np.tile([0.0, 0.0, 1.0], (len(g), 1)), nrm[tri]])
    return pts, normals


def edge_fraction(scene: Scene, elements, points: np.ndarray, normals: np.ndarray, chunk: int = 256) -> np.ndarray:
    """(N,) share of each point's unshadowed sky illuminance carried by
    elements that are partly occluded (their jittered exact rays disagree):
    how much of its light crosses a shadow edge within one element."""
    rv = ray_caster(scene)
    table = strata_directions(elements).astype(np.float64)          # (n, strata, 3)
    vectors = elements.directions * elements.energy[:, None]
    out = np.zeros(len(points))
    origins = offset_origins(points, normals.astype(np.float32))
    for s in range(0, len(points), chunk):
        o, nn = origins[s:s + chunk], normals[s:s + chunk]
        e = np.maximum(nn @ vectors.T, 0.0)                          # (c, n)
        pi, ei = np.nonzero(e > 0)
        d = table[ei]                                                # (m, strata, 3)
        rays = np.concatenate([np.repeat(o[pi], table.shape[1], axis=0),
                               d.reshape(-1, 3)], axis=1).astype(np.float32)
        hit = rv.occluded(rays).reshape(len(pi), -1).mean(axis=1)
        partial = (hit > 0) & (hit < 1)
        num = np.bincount(pi, e[pi, ei] * partial, minlength=len(o))
        out[s:s + chunk] = num / np.maximum(e.sum(axis=1), 1e-12)
    return out


def near_geometry(scene: Scene, points: np.ndarray, normals: np.ndarray, reach: float) -> np.ndarray:
    """(N,) bool: other geometry within about `reach` m of the point (a wall's
    foot, a roof beside a taller box): the probe `reach` m off the surface is
    nearer some other surface than its own."""
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(o3d.core.Tensor(scene.vertices.astype(np.float32)),
                     o3d.core.Tensor(scene.triangles.astype(np.uint32)))
    probe = (points + reach * normals).astype(np.float32)
    dist = rs.compute_distance(o3d.core.Tensor(probe)).numpy()
    return dist < 0.99 * reach


def heldout(n_boxes: int = 600, n_points: int = 2000, seed: int = 25, elements=None,
            reach: float = defaults.HELDOUT.near_geometry_m) -> HeldOut:
    """The held-out scene, n_points points seeing some sky, and their cause labels.

    elements: the sky split the shadow-edge label is measured with (its
    elements' size is what 'within one element' means)."""
    scene = heldout_scene(n_boxes, seed)
    rng = np.random.default_rng(seed)
    pts, nrm = surface_points(scene, 2 * n_points, rng)
    # drop points under a box (no sky): one exact ray straight up off the ground
    rv = ray_caster(scene)
    up = np.concatenate([offset_origins(pts, nrm.astype(np.float32)), np.tile([0, 0, 1.0], (len(pts), 1))], axis=1)
    ground = nrm[:, 2] > 0.99
    covered = ground & rv.occluded(up.astype(np.float32)) & (pts[:, 2] < 1e-6)
    keep = np.flatnonzero(~covered)
    # the same ground / box mix as asked: half and half of the kept points
    g, b = keep[pts[keep, 2] < 1e-6], keep[pts[keep, 2] >= 1e-6]
    take = np.concatenate([g[:n_points // 2], b[:n_points - min(len(g), n_points // 2)]])
    pts, nrm = pts[take], nrm[take]
    causes = {
        "ground": pts[:, 2] < 1e-6,
        "wall": np.abs(nrm[:, 2]) < 0.5,
        "roof": (pts[:, 2] >= 1e-6) & (nrm[:, 2] >= 0.5),
    }
    if elements is not None:
        causes["shadow_edge"] = edge_fraction(scene, elements, pts, nrm) >= defaults.HELDOUT.edge_share
    causes["near_geometry"] = near_geometry(scene, pts, nrm, reach)
    return HeldOut(scene, pts, nrm, causes)


def error_by_cause(rel: np.ndarray, causes: dict[str, np.ndarray]) -> dict[str, dict]:
    """{cause: {points, median, p95}} of |relative error| (N,) over the points
    of each label, plus "all"."""
    out = {"all": {"points": int(len(rel)), "median": float(np.median(rel)), "p95": float(np.percentile(rel, 95))}}
    for name in CAUSES:
        m = causes.get(name)
        if m is None or not m.any():
            continue
        out[name] = {"points": int(m.sum()), "median": float(np.median(rel[m])),
                     "p95": float(np.percentile(rel[m], 95))}
    return out
