"""Ray-buffer kernels for the raycast backend, compiled with numba.

Building the (point, element) rays is a gather per ray (origin, stratum
direction, a grazing fix). In numpy that took as long as Embree's traversal
itself (~45 ns per ray, one core: bench/illuminance.py before this module);
these loops write each ray once, in parallel over elements, at a few ns per
ray. numba caches the compiled code beside this file, so only the first run
after an install pays the compile (~2 s).

Layout: `rays` (M, 6) float32 [origin, unit direction] as open3d's
RaycastingScene takes them; a pair's flat index is row * n_pts + point, the
index into a row-major (rows, n_pts) energy array.
"""
from __future__ import annotations

import numba
import numpy as np

# numba's default layer probes TBB first and warns about the older TBB that
# open3d ships; the work-queue layer needs nothing and we call from one thread.
numba.config.THREADING_LAYER = "workqueue"


@numba.njit(parallel=True, cache=True)
def _row_counts(et):
    rows, n = et.shape
    out = np.zeros(rows + 1, np.int64)
    for r in numba.prange(rows):
        c = 0
        for p in range(n):
            if et[r, p] != 0.0:
                c += 1
        out[r + 1] = c
    return np.cumsum(out)


@numba.njit(parallel=True, cache=True)
def _fill_element_rays(et, offsets, origins, normals, table, cls, straddle, representative, rays, lin):
    rows, n = et.shape
    s = table.shape[1]
    for r in numba.prange(rows):
        k = offsets[r]
        for p in range(n):
            e = et[r, p]
            if e == 0.0:
                continue
            lin[k] = r * n + p
            c = cls[p] % s
            dx, dy, dz = table[r, c, 0], table[r, c, 1], table[r, c, 2]
            if e < straddle[r]:
                # the element straddles the point's plane: a stratum behind it
                # would graze the point's own surface, take the element's centre
                if dx * normals[p, 0] + dy * normals[p, 1] + dz * normals[p, 2] <= 0.0:
                    dx, dy, dz = representative[r, 0], representative[r, 1], representative[r, 2]
            rays[k, 0] = origins[p, 0]
            rays[k, 1] = origins[p, 1]
            rays[k, 2] = origins[p, 2]
            rays[k, 3] = dx
            rays[k, 4] = dy
            rays[k, 5] = dz
            k += 1


def count_pairs(et: np.ndarray) -> np.ndarray:
    """(rows + 1,) int64 offsets: row r's nonzero pairs are rays offsets[r] .. offsets[r+1]-1."""
    return _row_counts(np.ascontiguousarray(et, np.float32))


def element_rays(et: np.ndarray, offsets: np.ndarray, origins: np.ndarray, normals: np.ndarray,
                 table: np.ndarray, cls: np.ndarray, straddle: np.ndarray, representative: np.ndarray,
                 rays: np.ndarray) -> np.ndarray:
    """Fill rays (offsets[-1], 6) for every nonzero et (rows, N); returns lin (M,) int64.

    origins (N, 3) float32, normals (N, 3) float32 unit; table (rows, S, 3)
    float32: the direction of row r for points of class c is table[r, c % S];
    cls (N,) int64; a pair with et < straddle[r] whose direction lies behind
    the point's plane takes representative[r] instead (in front of the plane).
    """
    lin = np.empty(int(offsets[-1]), np.int64)
    _fill_element_rays(np.ascontiguousarray(et, np.float32), offsets, origins, normals,
                       np.ascontiguousarray(table, np.float32), cls, straddle.astype(np.float32),
                       np.ascontiguousarray(representative, np.float32), rays, lin)
    return lin


@numba.njit(parallel=True, cache=True)
def _fill_pair_rays(lin, n_pts, origins, normals, table, cls, rays):
    s = table.shape[1]
    for k in numba.prange(len(lin)):
        r = lin[k] // n_pts
        p = lin[k] - r * n_pts
        c = cls[p] % s
        dx, dy, dz = table[r, c, 0], table[r, c, 1], table[r, c, 2]
        dot = dx * normals[p, 0] + dy * normals[p, 1] + dz * normals[p, 2]
        if dot <= 0.0:   # behind the point's plane: mirror it in the plane
            dx -= 2.0 * dot * normals[p, 0]
            dy -= 2.0 * dot * normals[p, 1]
            dz -= 2.0 * dot * normals[p, 2]
            norm = np.sqrt(dx * dx + dy * dy + dz * dz)
            dx, dy, dz = dx / norm, dy / norm, dz / norm
        rays[k, 0] = origins[p, 0]
        rays[k, 1] = origins[p, 1]
        rays[k, 2] = origins[p, 2]
        rays[k, 3] = dx
        rays[k, 4] = dy
        rays[k, 5] = dz


def pair_rays(lin: np.ndarray, n_pts: int, origins: np.ndarray, normals: np.ndarray, table: np.ndarray,
              cls: np.ndarray, rays: np.ndarray) -> None:
    """Fill rays (len(lin), 6) for flat pairs lin = row * n_pts + point towards
    table[row, cls[point] % S], mirrored into the point's half-space if behind it."""
    _fill_pair_rays(np.asarray(lin, np.int64), int(n_pts), origins, normals,
                    np.ascontiguousarray(table, np.float32), cls, rays)
