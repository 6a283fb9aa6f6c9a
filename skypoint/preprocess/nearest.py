"""Nearest approach of every point to the camera trajectory (paper §4.2): the
LOD of a point is decided where the camera comes closest to it, where it needs
the most accuracy. The trajectory is the polyline through the frames' eyes, so
points between two frame samples are measured to the segment, not the samples.

Exact, without testing every segment for every point: the segments are cut
into groups of defaults.PREPROCESS.nearest_group_segments consecutive ones, each inside a sphere
(c, r). A point q is at least |q - c| - r from a group and at most |q - c| + r
from the polyline, so a group whose lower bound exceeds the best distance so
far cannot hold the nearest segment and is skipped. The loop over points is
compiled (numba, in parallel).
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.jit import numba


class PolylineDistance:
    """Nearest-approach queries against one polyline (F, 3) float64 m: build
    once per camera path, query per frame."""

    def __init__(self, polyline: np.ndarray, group: int = defaults.PREPROCESS.nearest_group_segments):
        line = np.asarray(polyline, np.float64).reshape(-1, 3)
        if line.shape[0] == 1:
            line = np.concatenate([line, line])
        self.centre = line.mean(axis=0)          # work near the origin: less cancellation
        line = line - self.centre
        self.a = line[:-1]
        self.ab = line[1:] - line[:-1]
        l2 = self.l2 = np.einsum("ij,ij->i", self.ab, self.ab)
        self.a_ab = np.einsum("ij,ij->i", self.a, self.ab)
        self.a2 = np.einsum("ij,ij->i", self.a, self.a)
        self.inv_l2 = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
        s = self.a.shape[0]
        self.groups = [(g, min(g + group, s)) for g in range(0, s, group)]
        # a sphere round each group's vertices holds its segments (convex)
        verts = [line[g0:g1 + 1] for g0, g1 in self.groups]
        self.sphere_c = np.array([(v.min(axis=0) + v.max(axis=0)) / 2 for v in verts])
        self.sphere_r = np.array([np.linalg.norm(v - c, axis=1).max() for v, c in zip(verts, self.sphere_c)])
        self.sphere_r *= 1 + 1e-12               # rounding of |v - c| must not shrink it

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) float64 m from each point (N, 3) to the polyline, and
        the nearest polyline point (N, 3) float64."""
        q = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3) - self.centre)
        dist = np.empty(q.shape[0])
        near = np.empty_like(q)
        bounds = np.array(self.groups, np.int64).reshape(-1, 2)
        _nearest(q, self.a, self.ab, self.inv_l2, bounds, self.sphere_c, self.sphere_r, dist, near)
        return dist, near + self.centre


@numba.njit(parallel=True, cache=True)
def _nearest(q, a, ab, inv_l2, groups, sphere_c, sphere_r, dist, near):
    n, n_groups = q.shape[0], groups.shape[0]
    for i in numba.prange(n):
        qx, qy, qz = q[i, 0], q[i, 1], q[i, 2]
        # an upper bound first, so far groups are skipped from the start
        best = np.inf
        for g in range(n_groups):
            dc = np.sqrt((qx - sphere_c[g, 0]) ** 2 + (qy - sphere_c[g, 1]) ** 2 + (qz - sphere_c[g, 2]) ** 2)
            best = min(best, dc + sphere_r[g])
        best2 = np.inf
        px = py = pz = 0.0
        for g in range(n_groups):
            dc = np.sqrt((qx - sphere_c[g, 0]) ** 2 + (qy - sphere_c[g, 1]) ** 2 + (qz - sphere_c[g, 2]) ** 2)
            if dc - sphere_r[g] > min(best, np.sqrt(best2)):
                continue
            for j in range(groups[g, 0], groups[g, 1]):
                rx, ry, rz = qx - a[j, 0], qy - a[j, 1], qz - a[j, 2]
                t = (rx * ab[j, 0] + ry * ab[j, 1] + rz * ab[j, 2]) * inv_l2[j]
                t = min(max(t, 0.0), 1.0)
                cx, cy, cz = a[j, 0] + t * ab[j, 0], a[j, 1] + t * ab[j, 1], a[j, 2] + t * ab[j, 2]
                d2 = (qx - cx) ** 2 + (qy - cy) ** 2 + (qz - cz) ** 2
                if d2 < best2:
                    best2, px, py, pz = d2, cx, cy, cz
        dist[i] = np.sqrt(best2)
        near[i, 0], near[i, 1], near[i, 2] = px, py, pz


def nearest_on_polyline(points: np.ndarray, polyline: "np.ndarray | PolylineDistance") -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) float64 m from each point (N, 3) to the polyline (F, 3)
    (or a PolylineDistance built on it), and the nearest polyline point (N, 3)."""
    index = polyline if isinstance(polyline, PolylineDistance) else PolylineDistance(polyline)
    return index.query(points)


def view_cosine(points: np.ndarray, normals: np.ndarray, eyes: np.ndarray) -> np.ndarray:
    """(N,) |cos| between each normal and the direction from the point to its eye."""
    d = np.asarray(eyes, np.float64) - np.asarray(points, np.float64)
    n = np.linalg.norm(d, axis=1)
    c = np.einsum("ij,ij->i", d, np.asarray(normals, np.float64)) / np.where(n > 0, n, 1.0)
    return np.where(n > 0, np.abs(c), 1.0)
