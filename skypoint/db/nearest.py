"""Nearest approach of every point to the camera trajectory (paper §4.2): the
LOD of a point is decided where the camera comes closest to it, where it needs
the most accuracy. The trajectory is the polyline through the frames' eyes, so
points between two frame samples are measured to the segment, not the samples.

Exact, without testing every segment for every point: the segments are cut
into groups of NEAREST_GROUP_SEGMENTS consecutive ones, each inside a sphere
(c, r). A point q is at least |q - c| - r from a group and at most |q - c| + r
from the polyline, so a group whose lower bound exceeds the best distance so
far cannot hold the nearest segment and is skipped (2x fewer pairs on a
600 m street path). Points go in blocks of NEAREST_BLOCK_POINTS so the
temporaries stay in cache: 5x faster than one pass over all pairs.
"""
from __future__ import annotations

import numpy as np

from skypoint.defaults import NEAREST_BLOCK_POINTS, NEAREST_GROUP_SEGMENTS


class PolylineDistance:
    """Nearest-approach queries against one polyline (F, 3) float64 m: build
    once per camera path, query per frame."""

    def __init__(self, polyline: np.ndarray, group: int = NEAREST_GROUP_SEGMENTS):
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
        q = np.asarray(points, np.float64).reshape(-1, 3) - self.centre
        dist = np.empty(q.shape[0])
        near = np.empty_like(q)
        for b in range(0, q.shape[0], NEAREST_BLOCK_POINTS):
            dist[b:b + NEAREST_BLOCK_POINTS], near[b:b + NEAREST_BLOCK_POINTS] = \
                self._block(q[b:b + NEAREST_BLOCK_POINTS])
        return dist, near + self.centre

    def _block(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = q.shape[0]
        if len(self.groups) == 1:
            return self._to_segments(q, 0, self.a.shape[0])
        to_c = np.sqrt(((q[:, None, :] - self.sphere_c[None]) ** 2).sum(axis=2))      # (n, G)
        lower = to_c - self.sphere_r
        bound = (to_c + self.sphere_r).min(axis=1)       # >= the distance to the polyline
        best = np.full(n, np.inf)
        near = np.zeros((n, 3))
        for g, (g0, g1) in enumerate(self.groups):
            sel = np.nonzero(lower[:, g] <= np.minimum(bound, best))[0]
            if sel.size == 0:
                continue
            d, p = self._to_segments(q[sel], g0, g1)
            better = d < best[sel]
            best[sel[better]] = d[better]
            near[sel[better]] = p[better]
        return best, near

    def _to_segments(self, q: np.ndarray, g0: int, g1: int) -> tuple[np.ndarray, np.ndarray]:
        """(distance (n,), nearest point (n, 3)) from centred points q (n, 3) to
        the nearest of segments g0..g1-1: the closest point a + t ab, t in
        [0, 1]. The segment is chosen on the expanded square distance (matrix
        products), the distance then measured directly (no cancellation)."""
        a, ab = self.a[g0:g1], self.ab[g0:g1]
        q_ab = q @ ab.T - self.a_ab[g0:g1]                                   # (q - a) . ab
        t = np.clip(q_ab * self.inv_l2[g0:g1], 0.0, 1.0)
        # |q - a - t ab|^2 - |q|^2 = -2 q.a + |a|^2 - 2 t (q - a).ab + t^2 |ab|^2
        d2 = (self.a2[g0:g1] - 2 * (q @ a.T)) + t * (t * self.l2[g0:g1] - 2 * q_ab)
        j = np.argmin(d2, axis=1)
        p = a[j] + t[np.arange(q.shape[0]), j][:, None] * ab[j]
        return np.linalg.norm(q - p, axis=1), p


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
