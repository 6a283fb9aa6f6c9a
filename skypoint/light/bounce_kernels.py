"""Compiled loops of the interreflection stage (skypoint/light/bounce.py):
the patches' barycentric layout, cosine-weighted gather rays, and the patch a
ray hit.

A triangle split L times along each edge has L^2 sub-triangles (patches).
Patch (i, j, flip) covers barycentric u in [i/L, (i+1)/L], v in [j/L, (j+1)/L]
on the side u + v < 1 (flip 0, i + j <= L - 1) or the other (flip 1,
i + j <= L - 2); its slot is offset[t] + 2 (i L + j) + flip, so 2 L^2 slots
a triangle, the invalid ones never looked up. Barycentric (u, v) are
Embree's: x = v0 + u (v1 - v0) + v (v2 - v0).
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba


@numba.njit(parallel=True, cache=True)
def slot_centres(slots, triangle, level, offset, corners, out):
    """out (M, 3): the centroid (m) of each patch slot (M,) of triangle[slot]
    (triangle (M,) int64, corners (T, 3, 3))."""
    for q in numba.prange(len(slots)):
        t = triangle[q]
        lv = level[t]
        local = slots[q] - offset[t]
        flip = local % 2
        i = (local // 2) // lv
        j = (local // 2) % lv
        u = (i + (2.0 if flip else 1.0) / 3.0) / lv
        v = (j + (2.0 if flip else 1.0) / 3.0) / lv
        for a in range(3):
            out[q, a] = corners[t, 0, a] + u * (corners[t, 1, a] - corners[t, 0, a]) \
                + v * (corners[t, 2, a] - corners[t, 0, a])


@numba.njit(cache=True, inline="always")
def slot_of(t, u, v, level, offset):
    """The slot of the patch of triangle t holding barycentric (u, v) (never an invalid one)."""
    lv = level[t]
    a, b = u * lv, v * lv
    i = min(max(int(a), 0), lv - 1)
    j = min(max(int(b), 0), lv - 1)
    if i + j > lv - 1:
        j = lv - 1 - i
    flip = 1 if (a - i) + (b - j) > 1.0 and i + j <= lv - 2 else 0
    return offset[t] + 2 * (i * lv + j) + flip


@numba.njit(parallel=True, cache=True)
def gather_rays(origins, normals, shifts, side, out):
    """Write side x side cosine-weighted rays per receiver into out (N * side^2, 6)
    float32: origins (N, 3), unit normals (N, 3), shifts (N, 2) in [0, 1) (each
    receiver's offset of the stratified grid)."""
    n = len(origins)
    k = side * side
    for p in numba.prange(n):
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        # a branchless orthonormal basis (Duff et al. 2017)
        sign = 1.0 if nz >= 0.0 else -1.0
        a = -1.0 / (sign + nz)
        b = nx * ny * a
        tx, ty, tz = 1.0 + sign * nx * nx * a, sign * b, -sign * nx
        bx, by, bz = b, sign + ny * ny * a, -ny
        for r in range(k):
            u1 = ((r // side) + shifts[p, 0]) / side
            u2 = ((r % side) + shifts[p, 1]) / side
            rad = np.sqrt(u1)
            phi = 2.0 * np.pi * u2
            x, y = rad * np.cos(phi), rad * np.sin(phi)
            z = np.sqrt(max(0.0, 1.0 - u1))
            q = p * k + r
            out[q, 0], out[q, 1], out[q, 2] = origins[p, 0], origins[p, 1], origins[p, 2]
            out[q, 3] = x * tx + y * bx + z * nx
            out[q, 4] = x * ty + y * by + z * ny
            out[q, 5] = x * tz + y * bz + z * nz


@numba.njit(parallel=True, cache=True)
def hit_slots(rays, prim, uv, face_normals, level, offset, out):
    """out (M,) int64: 2 slot + side of the patch each ray hit (side 1: its
    back, the face normal's far side), -1 where the ray left the scene."""
    miss = np.uint32(0xFFFFFFFF)
    for q in numba.prange(len(rays)):
        t = prim[q]
        if t == miss:
            out[q] = -1
            continue
        s = slot_of(t, uv[q, 0], uv[q, 1], level, offset)
        d = rays[q, 3] * face_normals[t, 0] + rays[q, 4] * face_normals[t, 1] + rays[q, 5] * face_normals[t, 2]
        out[q] = 2 * s + (1 if d > 0.0 else 0)


@numba.njit(parallel=True, cache=True)
def gather_mean(hits, exitance, k, out):
    """out (N,) float64: the mean over each receiver's k rays of exitance[hit]
    (rho x E of the hit patch side; 0 for rays that left the scene)."""
    for p in numba.prange(len(out)):
        acc = 0.0
        for r in range(p * k, (p + 1) * k):
            h = hits[r]
            if h >= 0:
                acc += exitance[h]
        out[p] = acc / k
