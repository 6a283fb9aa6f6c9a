"""Exact pixel-ray / triangle intersection (paper §4.1): the point a pixel of
the ID buffer stands for, computed from its view ray and its triangle in
float64, not by unprojecting the (24-bit) depth buffer."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.defaults import FOOTPRINT_MIN_COS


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
    """Möller–Trumbore for N rays against their own triangle.

    origin: (3,) or (N, 3) float64 ray start; directions: (N, 3) unit;
    corners: (N, 3, 3) float64 triangle corners.
    """
    d = np.asarray(directions, np.float64)
    o = np.broadcast_to(np.asarray(origin, np.float64), d.shape)
    v0, e1, e2 = corners[:, 0], corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    cross_len = np.linalg.norm(np.cross(e1, e2), axis=1)
    # |det| = |d . (e1 x e2)| = |cos| * 2 * area: parallel when |cos| ~ 0.
    ok = np.abs(det) > 1e-12 * np.maximum(cross_len, 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = np.einsum("ij,ij->i", d, q) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    u, v = _clamp_barycentric(u, v)
    points = v0 + u[:, None] * e1 + v[:, None] * e2
    t = np.where(ok, np.linalg.norm(points - o, axis=1), 0.0)
    cos = np.abs(det) / np.maximum(cross_len, 1e-300)
    valid = ok & (t > 0)
    return RayHits(valid, t, u, v, points, cos)


def _clamp_barycentric(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest barycentrics with u, v >= 0 and u + v <= 1 (in (u, v) space)."""
    u = np.maximum(u, 0.0)
    v = np.maximum(v, 0.0)
    over = u + v > 1.0
    s = np.where(over, u + v, 1.0)
    return np.where(over, u / s, u), np.where(over, v / s, v)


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
    at FOOTPRINT_MIN_COS for grazing views)."""
    return distance**2 * solid_angle / np.maximum(cos, FOOTPRINT_MIN_COS)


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
