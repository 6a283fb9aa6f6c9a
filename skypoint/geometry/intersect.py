"""Exact pixel-ray / triangle intersection (paper §4.1): the point a pixel of
the ID buffer stands for, computed from its view ray and its triangle in
float64, not by unprojecting the (24-bit) depth buffer."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.jit import numba


@dataclass(frozen=True)
class RayHits:
    """Where N rays meet their triangles.

    valid: (N,) bool, False where the ray is parallel to the plane or the
        plane lies behind the eye.
    t: (N,) float64 distance along the unit ray (m).
    u, v: (N,) float64 barycentrics of corners 1 and 2, clamped into the
        triangle (the raster may give a pixel whose centre ray passes a hair
        outside its triangle's edge).
    points: (N, 3) float64 v0 + u (v1 - v0) + v (v2 - v0): on the triangle.
    cos: (N,) float64 |cos| between the ray and the triangle's normal.
    """

    valid: np.ndarray
    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    points: np.ndarray
    cos: np.ndarray


def intersect_rays(origin: np.ndarray, directions: np.ndarray, corners: np.ndarray) -> RayHits:
    """Möller–Trumbore for N rays against their own triangle (compiled loop).

    origin: (3,) or (N, 3) float64 ray start; directions: (N, 3) unit;
    corners: (N, 3, 3) float64 triangle corners.
    """
    d = np.ascontiguousarray(directions, np.float64)
    o = np.ascontiguousarray(np.broadcast_to(np.asarray(origin, np.float64), d.shape))
    n = len(d)
    out = np.empty((n, 7))                       # t, u, v, point xyz, cos
    valid = np.empty(n, np.bool_)
    _moller_trumbore(o, d, np.ascontiguousarray(corners, np.float64), out, valid)
    return RayHits(valid, out[:, 0], out[:, 1], out[:, 2], out[:, 3:6], out[:, 6])


@numba.njit(parallel=True, cache=True)
def _moller_trumbore(o, d, corners, out, valid):
    for i in numba.prange(len(d)):
        v0x, v0y, v0z = corners[i, 0, 0], corners[i, 0, 1], corners[i, 0, 2]
        e1x, e1y, e1z = corners[i, 1, 0] - v0x, corners[i, 1, 1] - v0y, corners[i, 1, 2] - v0z
        e2x, e2y, e2z = corners[i, 2, 0] - v0x, corners[i, 2, 1] - v0y, corners[i, 2, 2] - v0z
        dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
        px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x      # d x e2
        det = e1x * px + e1y * py + e1z * pz
        nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x  # e1 x e2
        cross_len = np.sqrt(nx * nx + ny * ny + nz * nz)
        # |det| = |d . (e1 x e2)| = |cos| * 2 * area: parallel when |cos| ~ 0
        ok = abs(det) > 1e-12 * max(cross_len, 1e-300)
        inv = 1.0 / det if ok else 0.0
        sx, sy, sz = o[i, 0] - v0x, o[i, 1] - v0y, o[i, 2] - v0z
        u = (sx * px + sy * py + sz * pz) * inv
        qx, qy, qz = sy * e1z - sz * e1y, sz * e1x - sx * e1z, sx * e1y - sy * e1x      # s x e1
        v = (dx * qx + dy * qy + dz * qz) * inv
        # the nearest barycentrics inside the triangle (the raster may give a
        # pixel whose centre ray passes a hair outside its triangle's edge)
        u, v = max(u, 0.0), max(v, 0.0)
        if u + v > 1.0:
            w = u + v
            u, v = u / w, v / w
        hx, hy, hz = v0x + u * e1x + v * e2x, v0y + u * e1y + v * e2y, v0z + u * e1z + v * e2z
        t = np.sqrt((hx - o[i, 0]) ** 2 + (hy - o[i, 1]) ** 2 + (hz - o[i, 2]) ** 2) if ok else 0.0
        out[i, 0], out[i, 1], out[i, 2] = t, u, v
        out[i, 3], out[i, 4], out[i, 5] = hx, hy, hz
        out[i, 6] = abs(det) / max(cross_len, 1e-300)
        valid[i] = ok and t > 0.0


def pixel_solid_angle(path, k: int, directions: np.ndarray) -> np.ndarray:
    """(N,) sr: solid angle of the pixels whose centre rays are `directions`
    (N, 3) in frame k: (pixel area on the image plane at distance 1) * cos^3 of
    the angle off the optical axis."""
    w, h = path.resolution
    tan = np.tan(np.radians(path.fov_y) / 2)
    area = (2 * tan * path.aspect / w) * (2 * tan / h)
    _, _, fwd = path.basis(k)
    return area * np.clip(directions @ fwd, 0.0, 1.0) ** 3


def footprint(distance: np.ndarray, solid_angle: np.ndarray, cos: np.ndarray) -> np.ndarray:
    """(N,) m^2 surface a pixel covers: d^2 * omega / |cos theta| (cos clamped
    at defaults.ACQUIRE.footprint_min_cos for grazing views)."""
    return distance**2 * solid_angle / np.maximum(cos, defaults.ACQUIRE.footprint_min_cos)


@dataclass(frozen=True)
class PixelHits:
    """The surface behind the covered pixels of one frame's ID buffer.

    rows, cols: (N,) int64 pixel coordinates (top row 0); triangle: (N,) int64;
    directions: (N, 3) unit view rays; points: (N, 3) float64 m on the triangle;
    normals: (N, 3) unit face normals turned to face the eye; distance: (N,)
    float64 m along the ray; cos: (N,) |cos| between ray and normal.
    """

    rows: np.ndarray
    cols: np.ndarray
    triangle: np.ndarray
    directions: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    distance: np.ndarray
    cos: np.ndarray


def pixel_hits(scene, path, k: int, ids: np.ndarray, face_normals: np.ndarray | None = None,
               corners: np.ndarray | None = None) -> PixelHits:
    """Exact hits of frame k's pixel rays on the triangles of `ids` ((h, w)
    triangle index + 1, 0 = nothing); rays parallel to their plane are dropped.
    face_normals (T, 3) and corners (T, 3, 3): the scene's, when already built."""
    flat = np.flatnonzero(ids)
    rows, cols = np.divmod(flat, ids.shape[1])
    tri = ids.reshape(-1)[flat].astype(np.int64) - 1
    dirs = path.pixel_directions(k, rows, cols)
    corners = scene.vertices[scene.triangles[tri]] if corners is None else corners[tri]
    hits = intersect_rays(path.eyes[k], dirs, corners)
    keep = hits.valid
    tri, dirs = tri[keep], dirs[keep]
    normals = (scene.face_normals if face_normals is None else face_normals)[tri]
    normals = np.where((np.einsum("ij,ij->i", normals, dirs) > 0)[:, None], -normals, normals)
    return PixelHits(rows[keep], cols[keep], tri, dirs, hits.points[keep], normals, hits.t[keep], hits.cos[keep])
