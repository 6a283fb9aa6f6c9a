"""Per-point visibility of the fixed sky basis, and the sun's shadow at one
position: what relighting needs besides a sky (docs/relight.md#visibility).

For each point and cell, `rays` rays (at least 2^bits - 1) at jittered directions
inside the cell (a Fibonacci lattice in (cos Z, azimuth) rotated by a hash
of the point's position and the cell: stratified, and the same for a point
whatever batch or order it comes in, so results are reproducible and a
resumed run equals an uninterrupted one). A ray below the point's own plane
counts as not visible and is not cast. The fraction of rays that reach the
sky is stored as a level 0..2^bits - 1 (the count itself with 2^bits - 1
rays, dithered with more: quantisation noise of a dithered level is far
below a ray's binomial noise), `bits` per cell, in bytes_per_point uint8. Rays are built in
blocks of points by compiled loops and cast through the ray engine
(skypoint/light/rays.py), cell-major, so a run of consecutive rays shares
a cell and starts at neighbouring points: coherent packets for Embree.
The sun is one ray per point (the engines' `sun`), from the same origins as
a direct colouring's, so shadow edges agree with it exactly.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.sky_basis import SkyBasis

#: The golden ratio's fractional part: the azimuth step of the per-cell lattice.
_PHI = 0.6180339887498949


@numba.njit(cache=True, inline="always")
def _mix(h):
    """A 32-bit integer hash (lowbias32) of a uint64 holding 32 bits."""
    h = h & np.uint64(0xFFFFFFFF)
    h ^= h >> np.uint64(16)
    h = (h * np.uint64(0x7FEB352D)) & np.uint64(0xFFFFFFFF)
    h ^= h >> np.uint64(15)
    h = (h * np.uint64(0x846CA68B)) & np.uint64(0xFFFFFFFF)
    h ^= h >> np.uint64(16)
    return h


@numba.njit(cache=True, inline="always")
def _direction(hp, c, s, samples, cells):
    """Unit direction of sample s of cell c for a point of hash hp (cells: (C, 4) [mu_lo, mu_hi, a0, a1])."""
    h1 = _mix(np.uint64(hp) ^ (np.uint64(c) * np.uint64(0x9E3779B1)))
    h2 = _mix(h1 + np.uint64(0x632BE5AB))
    r1 = np.float64(h1) * (1.0 / 4294967296.0)
    r2 = np.float64(h2) * (1.0 / 4294967296.0)
    u = (s + r1) / samples
    v = r2 + s * _PHI
    v -= np.floor(v)
    mu = cells[c, 0] + u * (cells[c, 1] - cells[c, 0])
    az = cells[c, 2] + v * (cells[c, 3] - cells[c, 2])
    sz = np.sqrt(max(0.0, 1.0 - mu * mu))
    return sz * np.sin(az), sz * np.cos(az), mu


@numba.njit(parallel=True, cache=True)
def _count_rays(hashes, normals, cells, samples):
    """(C + 1,) int64 offsets: the rays of cell c (points facing them) are offsets[c] .. offsets[c+1]-1."""
    n, nc = len(hashes), cells.shape[0]
    out = np.zeros(nc + 1, np.int64)
    for c in numba.prange(nc):
        k = 0
        for s in range(samples):
            for p in range(n):
                dx, dy, dz = _direction(hashes[p], c, s, samples, cells)
                if dx * normals[p, 0] + dy * normals[p, 1] + dz * normals[p, 2] > 0.0:
                    k += 1
        out[c + 1] = k
    return np.cumsum(out)


@numba.njit(parallel=True, cache=True)
def _fill_rays(hashes, origins, normals, cells, samples, offsets, rays, point_of):
    n, nc = len(hashes), cells.shape[0]
    for c in numba.prange(nc):
        k = offsets[c]
        for s in range(samples):
            for p in range(n):
                dx, dy, dz = _direction(hashes[p], c, s, samples, cells)
                if dx * normals[p, 0] + dy * normals[p, 1] + dz * normals[p, 2] > 0.0:
                    rays[k, 0], rays[k, 1], rays[k, 2] = origins[p, 0], origins[p, 1], origins[p, 2]
                    rays[k, 3], rays[k, 4], rays[k, 5] = dx, dy, dz
                    point_of[k] = p
                    k += 1


@numba.njit(parallel=True, cache=True)
def _count_visible(offsets, point_of, occluded, counts):
    """counts (n, C) uint8 += each cell's visible rays per point."""
    for c in numba.prange(len(offsets) - 1):
        for k in range(offsets[c], offsets[c + 1]):
            if not occluded[k]:
                counts[point_of[k], c] += 1


@numba.njit(parallel=True, cache=True)
def _quantise_pack(counts, hashes, rays, levels, bits, out):
    """out (n, B) uint8: each cell's visible fraction count / rays as a
    level 0..levels, `bits` per cell. With rays == levels the count itself;
    with more rays rounded by a dither keyed on the point and cell, so the
    stored level is an unbiased estimate of the fraction (x levels)."""
    n, nc = counts.shape
    per = 8 // bits
    for p in numba.prange(n):
        for b in range(out.shape[1]):
            v = 0
            for c in range(b * per, min(nc, (b + 1) * per)):
                if rays == levels:
                    q = counts[p, c]
                else:
                    h = _mix(np.uint64(hashes[p]) ^ (np.uint64(c) * np.uint64(0x85EBCA77)) ^ np.uint64(0x27D4EB2F))
                    q = int(np.floor(counts[p, c] * levels / rays + np.float64(h) * (1.0 / 4294967296.0)))
                    q = min(q, levels)
                v |= q << ((c - b * per) * bits)
            out[p, b] = v


def cell_visibility(rays, basis: SkyBasis, points: np.ndarray, normals: np.ndarray, hashes: np.ndarray,
                    block: int = defaults.RELIGHT.ray_block_points) -> np.ndarray:
    """(N, basis.bytes_per_point) uint8 packed visible-ray counts of N points
    (local positions (N, 3), unit normals (N, 3), point_hash values (N,) uint32)
    against a ray engine `rays` (skypoint.light.rays.ray_caster). Pure: the
    same inputs give the same bytes; memory is one block's rays."""
    from skypoint.light.raycast import offset_origins

    n = len(points)
    out = np.zeros((n, basis.bytes_per_point), np.uint8)
    cells = np.stack([np.cos(basis.bounds[:, 1]), np.cos(basis.bounds[:, 0]),
                      basis.bounds[:, 2], basis.bounds[:, 3]], axis=1).astype(np.float64)
    normals = np.ascontiguousarray(normals, np.float64)
    origins = offset_origins(points, normals)
    hashes = np.ascontiguousarray(hashes, np.uint32)
    for s in range(0, n, block):
        e = min(n, s + block)
        offsets = _count_rays(hashes[s:e], normals[s:e], cells, basis.rays)
        m = int(offsets[-1])
        buf = rays.buffer(m)
        point_of = np.empty(m, np.int32)
        _fill_rays(hashes[s:e], origins[s:e], normals[s:e], cells, basis.rays, offsets, buf, point_of)
        counts = np.zeros((e - s, basis.cells), np.uint8)
        _count_visible(offsets, point_of, rays.occluded(buf), counts)
        _quantise_pack(counts, hashes[s:e], basis.rays, basis.samples, basis.bits, out[s:e])
    return out


def sun_visible(rays, points: np.ndarray, normals: np.ndarray, sun) -> np.ndarray:
    """(N,) uint8 1 where the sun (a skypoint.sky Sun) is unshadowed and in
    front of the point's plane, else 0: the rays of a direct colouring's sun."""
    from skypoint.light.raycast import offset_origins

    if sun is None or sun.direct_normal_illuminance <= 0:
        return np.zeros(len(points), np.uint8)
    normals = np.asarray(normals, np.float32)
    lit = normals @ np.asarray(sun.direction, np.float32) > 0
    return rays.sun(offset_origins(points, normals), sun.direction, lit).astype(np.uint8)
