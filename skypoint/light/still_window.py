"""The still's K x K pooling windows (skypoint/light/still_pooled.py): the
pixels of one plane around each pixel, whose residual rays' visible fraction
it shares, and the interleaved sampling starts that spread a window's
samples over the dropped elements (Keller & Heidrich 2001). See docs/lod.md#pooled.
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba

#: Two pixels share a plane when their normals are equal and their plane
#: offsets n.x differ by under PLANE_TOL_M + PLANE_TOL_REL * distance (m); they
#: pool only within (radius + 1.5) footprints (d theta / cos) of each other and
#: at most POOL_REACH_M apart: far pixels (metres wide) pool little, so a
#: shadow edge on a far wall stays sharp (docs/lod.md#pooled).
POOL_REACH_M = 1.0
PLANE_TOL_M, PLANE_TOL_REL = 1e-3, 1e-4


@numba.njit(cache=True, inline="always")
def _same_plane(index, label, offset, tol, points, reach, p, yy, xx):
    o = index[yy, xx]
    if o < 0 or label[o] != label[p] or abs(offset[o] - offset[p]) > tol[p]:
        return False
    d2 = 0.0
    for c in range(3):
        d2 += (points[o, c] - points[p, c]) ** 2
    return d2 <= reach[p] * reach[p]


@numba.njit(parallel=True, cache=True)
def _window_counts(index, rows, cols, label, offset, tol, points, reach, radius, out):
    h, w = index.shape
    for p in numba.prange(len(rows)):
        y, x = rows[p], cols[p]
        c = 0
        for yy in range(max(0, y - radius), min(h, y + radius + 1)):
            for xx in range(max(0, x - radius), min(w, x + radius + 1)):
                if _same_plane(index, label, offset, tol, points, reach, p, yy, xx):
                    c += 1
        out[p] = c


@numba.njit(parallel=True, cache=True)
def _pool(index, rows, cols, label, offset, tol, points, reach, radius, seen, cast, dropped, kept, kept_all, out):
    h, w = index.shape
    for p in numba.prange(len(rows)):
        y, x = rows[p], cols[p]
        sd = np.zeros(3)
        sc = np.zeros(3)
        for yy in range(max(0, y - radius), min(h, y + radius + 1)):
            for xx in range(max(0, x - radius), min(w, x + radius + 1)):
                if _same_plane(index, label, offset, tol, points, reach, p, yy, xx):
                    o = index[yy, xx]
                    for c in range(3):
                        sd[c] += seen[o, c]
                        sc[c] += cast[o, c]
        for c in range(3):
            if sc[c] > 0.0:
                f = sd[c] / sc[c]
            elif kept_all[p, c] > 0.0:
                f = kept[p, c] / kept_all[p, c]
            else:
                f = 1.0
            out[p, c] = dropped[p, c] * f


class Window:
    """The K x K same-plane neighbourhoods of an image's pixels."""

    def __init__(self, shape, rows, cols, group, normals_g, points, distance, cos, pixel_angle: float, pool: int):
        self.rows, self.cols, self.radius = np.asarray(rows, np.int64), np.asarray(cols, np.int64), (pool - 1) // 2
        self.index = np.full(shape, -1, np.int64)
        self.index[self.rows, self.cols] = np.arange(len(self.rows))
        self.label = np.asarray(group, np.int64)
        self.offset = np.einsum("ij,ij->i", normals_g[group].astype(np.float64), points)
        self.tol = PLANE_TOL_M + PLANE_TOL_REL * np.asarray(distance, np.float64)
        self.points = np.ascontiguousarray(points, np.float64)
        # a pixel's footprint on its plane is ~ d theta / cos long (POOL_REACH_M)
        self.reach = np.minimum((self.radius + 1.5) * pixel_angle * np.asarray(distance, np.float64) / np.maximum(
            np.asarray(cos, np.float64), 0.02), POOL_REACH_M)

    def _args(self):
        return (self.index, self.rows, self.cols, self.label, self.offset, self.tol, self.points, self.reach,
                self.radius)

    def counts(self) -> np.ndarray:
        """(N,) int64 m_p: pixels of p's plane in its window (itself included)."""
        out = np.zeros(len(self.rows), np.int64)
        _window_counts(*self._args(), out)
        return out

    def pool(self, seen, cast, dropped, kept, kept_all) -> np.ndarray:
        """(N, 3) the residual: dropped_p (its unshadowed dropped RGB) times the
        visible fraction of the residual rays cast in p's window, sum seen / sum
        cast (per channel); a window without one takes p's kept elements'
        visible fraction kept / kept_all. Arguments (N, 3) per pixel."""
        out = np.zeros((len(self.rows), 3))
        arrays = [np.ascontiguousarray(a, np.float64) for a in (seen, cast, dropped, kept, kept_all)]
        _pool(*self._args(), *arrays, out)
        return out


def interleaved_start(rows, cols, pool: int, jitter: np.ndarray) -> np.ndarray:
    """(N,) float32 in [0, 1): where each pixel's systematic sampling starts,
    (phase + jitter) / K^2 with the phase the pixel's place in its K x K tile
    (a fixed scramble), so a window's pixels start in different strata."""
    k2 = pool * pool
    perm = np.random.default_rng(11).permutation(k2)
    phase = perm[(np.asarray(rows) % pool) * pool + np.asarray(cols) % pool]
    return ((phase + np.asarray(jitter, np.float64)) / k2).astype(np.float32)
