"""Ray-buffer kernels for the raycast backend, compiled with numba.

Building the (point, element) rays is a gather per ray (origin, stratum
direction, a grazing fix); these loops write each ray once, in parallel over
elements. numba caches the compiled code beside this file, so only the first
run after an install pays the compile.

Layout: `rays` (M, 6) float32 [origin, unit direction] as open3d's
RaycastingScene takes them; a pair's flat index is row * n_pts + point, the
index into a row-major (rows, n_pts) energy array.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from skypoint import defaults
from skypoint.jit import numba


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


#: The geometry of a chunk's sky rays, as every compiled ray loop takes it
#: (a namedtuple, so numba passes it as one argument; build it with ray_geometry).
RayGeometry = namedtuple("RayGeometry", ["origins", "normals", "table", "cls", "straddle", "representative"])
RayGeometry.__doc__ = """The rays of N points towards n elements.

origins (N, 3) float32 ray origins; normals (N, 3) float32 unit; table
(n, S, 3) float32: element r's direction for points of stratum class c is
table[r, c % S]; cls (N,) int64 each point's class; straddle (n,) float32:
a pair with E_i under straddle[r] whose direction lies behind the point's
plane takes representative[r] (n, 3) float32 instead (element_direction)."""


def ray_geometry(origins: np.ndarray, normals: np.ndarray, table: np.ndarray, cls: np.ndarray,
                 straddle: np.ndarray, representative: np.ndarray) -> RayGeometry:
    """A RayGeometry with each array in the dtype and layout the compiled loops take."""
    return RayGeometry(np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(normals, np.float32),
                       np.ascontiguousarray(table, np.float32), np.ascontiguousarray(cls, np.int64),
                       np.ascontiguousarray(straddle, np.float32),
                       np.ascontiguousarray(representative, np.float32))


@numba.njit(cache=True, inline="always")
def element_direction(r, p, e, geometry):
    """Direction of point p's ray towards element r (its unshadowed E_i e;
    geometry a RayGeometry): the element's direction for p's stratum class;
    where the element straddles p's plane (e < straddle[r]) and that
    direction lies behind it, the element's centre instead (a ray behind the
    plane would graze p's own surface). Every compiled ray loop casts these rays."""
    table, normals = geometry.table, geometry.normals
    c = geometry.cls[p] % table.shape[1]
    dx, dy, dz = table[r, c, 0], table[r, c, 1], table[r, c, 2]
    if e < geometry.straddle[r] and dx * normals[p, 0] + dy * normals[p, 1] + dz * normals[p, 2] <= 0.0:
        representative = geometry.representative
        dx, dy, dz = representative[r, 0], representative[r, 1], representative[r, 2]
    return dx, dy, dz


@numba.njit(parallel=True, cache=True)
def _fill_element_rays(et, offsets, geometry, rays):
    rows, n = et.shape
    origins = geometry.origins
    for r in numba.prange(rows):
        k = offsets[r]
        for p in range(n):
            e = et[r, p]
            if e == 0.0:
                continue
            dx, dy, dz = element_direction(r, p, e, geometry)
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


def element_rays(et: np.ndarray, offsets: np.ndarray, geometry: RayGeometry, rays: np.ndarray) -> None:
    """Fill rays (offsets[-1], 6) for every nonzero et (rows, N), row by row:
    origin and element_direction of each pair (geometry: ray_geometry's).
    Ray k is the k-th nonzero of et in row-major order (see scale_pairs)."""
    _fill_element_rays(np.ascontiguousarray(et, np.float32), offsets, geometry, rays)


@numba.njit(parallel=True, cache=True)
def _scale_pairs(et, offsets, factor):
    rows, n = et.shape
    for r in numba.prange(rows):
        k = offsets[r]
        for p in range(n):
            if et[r, p] != 0.0:
                et[r, p] *= factor[k]
                k += 1


def scale_pairs(et: np.ndarray, offsets: np.ndarray, factor: np.ndarray) -> None:
    """Multiply the k-th nonzero of et (rows, N) by factor[k] (the visibility of
    ray k of element_rays: bool or float32), in place."""
    _scale_pairs(et, offsets, factor)


# --- LOD plan and the sampled residual (paper §3.3) -------------------------
# The plan needs each point's E_i in ascending order; numpy's row sort plus
# cumsum and masks on a (points, elements) array could cost more than the rays
# LOD saves. Here a point whose allowance is below its smallest E_i (the common
# case near the path) needs one pass, the others a histogram and a sort of
# the one bin where the running sum crosses the allowance.

#: Linear bins of [0, max E_i] of the plan's histogram (a compile-time global).
PLAN_BINS = defaults.LOD.plan_bins


@numba.njit(cache=True)
def _sorted_bin(buf, m, b, scale, nb, work):
    """The values of buf[:m] in histogram bin b (bins of width 1/scale), sorted, in work."""
    w = 0
    for i in range(m):
        if min(int(buf[i] * scale), nb - 1) == b:
            work[w] = buf[i]
            w += 1
    part = work[:w]
    part.sort()
    return part


@numba.njit(cache=True)
def _kth_smallest(buf, m, k, scale, count, work):
    """The k-th smallest (0-based) of buf[:m], by the histogram count (bins of width 1/scale)."""
    acc = 0
    b = 0
    while acc + count[b] <= k:
        acc += count[b]
        b += 1
    return _sorted_bin(buf, m, b, scale, len(count), work)[k - acc]


@numba.njit(parallel=True, cache=True)
def _plan_columns(et, allowed, min_elements, thr, used):
    n_el, n = et.shape
    nb = PLAN_BINS
    block = 64
    for blk in numba.prange((n + block - 1) // block):
        p0, p1 = blk * block, min(n, (blk + 1) * block)
        # copy the block's columns row by row: reading one column of the
        # element-major array would touch a page per element for every point
        tile = np.empty((block, n_el), np.float32)
        for r in range(n_el):
            for p in range(p0, p1):
                tile[p - p0, r] = et[r, p]
        buf = np.empty(n_el, np.float32)
        work = np.empty(n_el, np.float32)
        count = np.empty(nb, np.int64)
        total = np.empty(nb, np.float32)
        for p in range(p0, p1):
            m = 0
            lo = np.float32(np.inf)
            hi = np.float32(0.0)
            for r in range(n_el):
                e = tile[p - p0, r]
                if e > 0.0:
                    buf[m] = e
                    m += 1
                    lo = min(lo, e)
                    hi = max(hi, e)
            a = allowed[p]
            if m == 0:
                thr[p], used[p] = np.inf, 0
                continue
            if a <= lo:             # even the smallest E_i is over the allowance: keep all
                thr[p], used[p] = lo, m
                continue
            scale = nb / (hi * 1.000001)
            count[:] = 0
            total[:] = 0.0
            for i in range(m):
                b = min(int(buf[i] * scale), nb - 1)
                count[b] += 1
                total[b] += buf[i]
            # c = how many of the smallest E_i sum to less than the allowance
            run = np.float32(0.0)
            c = 0
            b = 0
            while b < nb and run + total[b] < a:
                run += total[b]
                c += count[b]
                b += 1
            if b < nb and count[b] > 0:     # the crossing bin, value by value
                part = _sorted_bin(buf, m, b, scale, nb, work)
                for i in range(len(part)):
                    run += part[i]
                    if run < a:
                        c += 1
                    else:
                        break
            j = min(max(m - c, min(min_elements, m)), m)
            if j == 0:
                thr[p], used[p] = np.inf, 0
                continue
            t = max(_kth_smallest(buf, m, m - j, scale, count, work), np.float32(1e-30))
            k = 0
            for i in range(m):              # ties at the threshold are kept too
                if buf[i] >= t:
                    k += 1
            thr[p], used[p] = t, k


def plan_columns(et: np.ndarray, allowed: np.ndarray, min_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(threshold (N,) float32, used (N,) int32) for unshadowed E_i et (n, N) and
    per-point residual allowances (N,) lux; skypoint.light.lod.plan_lod's rule."""
    n = et.shape[1]
    thr = np.empty(n, np.float32)
    used = np.empty(n, np.int32)
    _plan_columns(et, np.asarray(allowed, np.float32), int(min_elements), thr, used)
    return thr, used


@numba.njit(parallel=True, cache=True)
def _thin_below(et, thr, offset):
    n_el, n = et.shape
    block = 64
    for b in numba.prange((n + block - 1) // block):
        p0, p1 = b * block, min(n, (b + 1) * block)
        m = p1 - p0
        acc = np.empty(m, np.float32)
        inv = np.empty(m, np.float32)
        for q in range(m):
            acc[q] = offset[p0 + q]
            t = thr[p0 + q]
            inv[q] = np.float32(1.0) / t if t > 0.0 else np.float32(0.0)
        for r in range(n_el):
            row = et[r, p0:p1]
            for q in range(m):          # branch-free, so it vectorises
                e = row[q]
                dim = (e != 0.0) & (e * inv[q] < 1.0)
                a = acc[q] + (e * inv[q] if dim else np.float32(0.0))
                fire = a >= 1.0
                acc[q] = a - (np.float32(1.0) if fire else np.float32(0.0))
                row[q] = np.float32(0.0) if (dim and not fire) else e


def thin_below(et: np.ndarray, thr: np.ndarray, offset: np.ndarray) -> None:
    """Sample the E_i < thr[p] of et (n, N) in place with probability E_i / thr
    (systematic, in element order from offset[p] in [0, 1)): the unsampled are
    zeroed. Weighting a sampled one by thr / E_i (weighted_sums) makes the sum
    an unbiased estimate of the whole, every sampled ray carrying thr lux."""
    _thin_below(et, np.asarray(thr, np.float32), np.asarray(offset, np.float32))


@numba.njit(parallel=True, cache=True)
def _weighted_sums(et, thr, colour, out):
    n_el, n = et.shape
    block = 64
    for b in numba.prange((n + block - 1) // block):
        p0, p1 = b * block, min(n, (b + 1) * block)
        m = p1 - p0
        s0 = np.zeros(m, np.float64)
        s1 = np.zeros(m, np.float64)
        s2 = np.zeros(m, np.float64)
        t = thr[p0:p1]
        for r in range(n_el):
            c0, c1, c2 = colour[r, 0], colour[r, 1], colour[r, 2]
            row = et[r, p0:p1]
            for q in range(m):          # branch-free, so it vectorises
                e = row[q]
                w = max(e, t[q]) if e != 0.0 else np.float32(0.0)
                s0[q] += w * c0
                s1[q] += w * c1
                s2[q] += w * c2
        for q in range(m):
            out[p0 + q, 0] = s0[q]
            out[p0 + q, 1] = s1[q]
            out[p0 + q, 2] = s2[q]


def weighted_sums(et: np.ndarray, thr: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """(N, 3) float64 sum over the nonzero E_i of et (n, N) of max(E_i, thr[p])
    times colour (n, 3): kept elements count their E_i, sampled ones thr."""
    out = np.zeros((et.shape[1], 3), np.float64)
    _weighted_sums(et, np.asarray(thr, np.float32), np.ascontiguousarray(colour, np.float64), out)
    return out


@numba.njit(parallel=True, cache=True)
def _thin_pooled(et, thr, offset, sparsity, colour, all_, kept):
    n_el, n = et.shape
    block = 64
    for b in numba.prange((n + block - 1) // block):
        p0, p1 = b * block, min(n, (b + 1) * block)
        m = p1 - p0
        a0, a1, a2 = np.zeros(m, np.float32), np.zeros(m, np.float32), np.zeros(m, np.float32)
        k0, k1, k2 = np.zeros(m, np.float32), np.zeros(m, np.float32), np.zeros(m, np.float32)
        acc = np.empty(m, np.float32)
        step = np.empty(m, np.float32)
        t = thr[p0:p1]
        for q in range(m):
            acc[q] = offset[p0 + q]
            step[q] = np.float32(1.0) / (sparsity * t[q]) if t[q] > 0.0 else np.float32(0.0)
        for r in range(n_el):
            c0, c1, c2 = colour[r, 0], colour[r, 1], colour[r, 2]
            row = et[r, p0:p1]
            for q in range(m):          # branch-free, so it vectorises
                e = row[q]
                a0[q] += e * c0
                a1[q] += e * c1
                a2[q] += e * c2
                hi = e >= t[q]
                wk = e if hi else np.float32(0.0)
                k0[q] += wk * c0
                k1[q] += wk * c1
                k2[q] += wk * c2
                dim = (e != 0.0) & (not hi)
                x = acc[q] + (e * step[q] if dim else np.float32(0.0))
                fire = x >= 1.0
                acc[q] = x - (np.float32(1.0) if fire else np.float32(0.0))
                row[q] = np.float32(0.0) if (dim and not fire) else e
        for q in range(m):
            all_[p0 + q, 0], all_[p0 + q, 1], all_[p0 + q, 2] = a0[q], a1[q], a2[q]
            kept[p0 + q, 0], kept[p0 + q, 1], kept[p0 + q, 2] = k0[q], k1[q], k2[q]


def thin_pooled(et: np.ndarray, thr: np.ndarray, offset: np.ndarray, sparsity: float,
                colour: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample the E_i < thr[p] of et (n, N) in place with probability
    E_i / (sparsity * thr[p]) (thin_below's systematic rule, each sampled ray
    carrying sparsity * thr lux), in the same pass as the sums that would
    need two more: returns ((N, 3), (N, 3)) float64, the sum over all of et
    of E_i times colour (n, 3), and over the kept E_i >= thr[p]."""
    n = et.shape[1]
    all_, kept = np.zeros((n, 3)), np.zeros((n, 3))
    _thin_pooled(et, np.asarray(thr, np.float32), np.asarray(offset, np.float32), np.float32(sparsity),
                 np.ascontiguousarray(colour, np.float32), all_, kept)
    return all_, kept


@numba.njit(parallel=True, cache=True)
def _kept_and_sampled(et, fraction, thr, colour, luma, sparsity, kept, dim, cast):
    n_el, n = et.shape
    block = 64
    for b in numba.prange((n + block - 1) // block):
        p0, p1 = b * block, min(n, (b + 1) * block)
        m = p1 - p0
        k0, k1, k2 = np.zeros(m, np.float32), np.zeros(m, np.float32), np.zeros(m, np.float32)
        d = np.zeros(m, np.float32)
        u = np.zeros(m, np.float32)
        t = thr[p0:p1]
        for r in range(n_el):
            c0, c1, c2, y = colour[r, 0], colour[r, 1], colour[r, 2], luma[r]
            row = et[r, p0:p1]
            seen = fraction[r, p0:p1]
            for q in range(m):
                e = row[q]
                if e == 0.0:
                    continue
                f = seen[q]
                if e >= t[q]:
                    k0[q] += e * f * c0
                    k1[q] += e * f * c1
                    k2[q] += e * f * c2
                else:
                    d[q] += sparsity * t[q] * y * f
                    u[q] += sparsity * t[q] * y
        for q in range(m):
            kept[p0 + q, 0], kept[p0 + q, 1], kept[p0 + q, 2] = k0[q], k1[q], k2[q]
            dim[p0 + q] = d[q]
            cast[p0 + q] = u[q]


def kept_and_sampled(et: np.ndarray, fraction: np.ndarray, thr: np.ndarray, colour: np.ndarray, luma: np.ndarray,
                     sparsity: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """After the cast, the pooled residual's sums over et (n, N), the E_i as
    planned (kept >= thr[p], sampled below), and fraction (n, N) float32 each
    pair's visible fraction (the ray engine's visible_fraction): ((N, 3)
    float64 the kept E_i times their visible fraction times colour (n, 3),
    (N,) float64 the sampled ones' visible fraction times sparsity * thr[p]
    times luma (n,), the colours' luminance, (N,) float64 the same unshadowed)."""
    n = et.shape[1]
    kept, dim, cast = np.zeros((n, 3)), np.zeros(n), np.zeros(n)
    _kept_and_sampled(et, np.ascontiguousarray(fraction, np.float32), np.asarray(thr, np.float32),
                      np.ascontiguousarray(colour, np.float32), np.ascontiguousarray(luma, np.float32),
                      np.float32(sparsity), kept, dim, cast)
    return kept, dim, cast
