"""Still-image light with the LOD residual pooled in image space (raycast):
`skypoint render --lod-pool K`, and the still's compiled ray loop.

The LOD rule is the paper's (§3.3): pixel p keeps its top elements, one ray
each. Its residual (the dropped elements' light) is its unshadowed residual
times the visible fraction pooled over the pixels of its plane in the K x K
window around it, sampled with interleaved starts (Keller & Heidrich 2001).
K = 1 does not pool (the engine's estimator). With Embree the rays go
straight into packets (skypoint.light.embree), else through a buffer and
RaycastVisibility.occluded. See docs/lod.md#pooled.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.jit import numba
from skypoint.light.embree import PACKET, coprime_stride, new_packet, trace_packet
from skypoint.light.ray_kernels import element_direction
from skypoint.light.result import Illuminance, LodInputs

#: Pixels per task of the compiled loop: blocks of pixels in Morton /
#: stratum-class order (RaycastBackend.order), every element inside.
TASK_PIXELS = defaults.RAYCAST.still_task_pixels
#: Two pixels share a plane when their normals are equal and their plane
#: offsets n.x differ by under PLANE_TOL_M + PLANE_TOL_REL * distance (m); they
#: pool only within (radius + 1.5) footprints (d theta / cos) of each other and
#: at most POOL_REACH_M apart: far pixels (metres wide) pool little, so a
#: shadow edge on a far wall stays sharp (docs/lod.md#pooled).
POOL_REACH_M = 1.0
PLANE_TOL_M, PLANE_TOL_REL = 1e-3, 1e-4


def check_pool(pool: int) -> int:
    """The window side K: an odd integer >= 1."""
    if int(pool) != pool or pool < 1 or pool % 2 == 0:
        raise InputError(f"--lod-pool must be an odd number of pixels >= 1, got {pool}")
    return int(pool)


def normal_groups(triangle: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(group (N,) int64, unique normals (G, 3) float32): pixels of one plane
    orientation share a group (first by triangle, then by its normal)."""
    tri_u, first, inv = np.unique(triangle, return_index=True, return_inverse=True)
    n_tri = np.asarray(normals, np.float32)[first]
    uniq, ginv = np.unique(n_tri, axis=0, return_inverse=True)
    return ginv.ravel()[inv.ravel()].astype(np.int64), uniq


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


@numba.njit(cache=True, inline="always")
def _emit(q, t, cumd, ts, start, count, code, write):
    """Pixel q's sampled dropped elements: systematic sampling, in element order,
    at spacing ts[q] along their running sum cumd[t] from start[q] * ts[q]
    (thin_below's rule at threshold ts). Not write: count[r + 1] += 1 per
    sample of element r; write: code[count[r]] = q and count[r] += 1."""
    step = ts[q]
    n_el = cumd.shape[1] - 1
    rest = cumd[t, n_el]
    if step > 0.0 and rest > 0.0:
        u = start[q] * step
        lo = 0
        while u < rest:
            hi = n_el - 1                   # the element whose share of the running sum holds u
            while lo < hi:
                mid = (lo + hi) // 2
                if cumd[t, mid + 1] > u:
                    hi = mid
                else:
                    lo = mid + 1
            if write:
                code[count[lo]] = q
                count[lo] += 1
            else:
                count[lo + 1] += 1
            u += step


@numba.njit(cache=True)
def _block_samples(p0, p1, tb, cumd, ts, start, n_el):
    """The sampled dropped elements of pixels p0..p1 by element: (offsets
    (n_el + 1,), pixels): element r's samples are pixels[offsets[r]:offsets[r + 1]]."""
    count = np.zeros(n_el + 1, np.int64)
    dummy = np.empty(0, np.int32)
    for q in range(p0, p1):
        _emit(q, tb[q], cumd, ts, start, count, dummy, False)
    for r in range(n_el):
        count[r + 1] += count[r]
    offsets = count.copy()
    pixels = np.empty(offsets[n_el], np.int32)
    for q in range(p0, p1):
        _emit(q, tb[q], cumd, ts, start, count, pixels, True)
    return offsets, pixels


@numba.njit(parallel=True, cache=True)
def _dropped(lg, jq, es, srt, colour, all_rgb, out):
    """out (N, 3): each pixel's unshadowed sky RGB less its kept elements'."""
    for q in numba.prange(len(lg)):
        g = lg[q]
        k0, k1, k2 = 0.0, 0.0, 0.0
        for i in range(jq[q]):
            r, e = srt[g, i], es[g, i]
            k0 += e * colour[r, 0]
            k1 += e * colour[r, 1]
            k2 += e * colour[r, 2]
        out[q, 0] = max(all_rgb[g, 0] - k0, 0.0)
        out[q, 1] = max(all_rgb[g, 1] - k1, 0.0)
        out[q, 2] = max(all_rgb[g, 2] - k2, 0.0)


@numba.njit(cache=True, inline="always")
def _accumulate(r, c, seen, lg, eg, ts, colour, kept, sampled, cast):
    """Add the ray of code c towards element r, which sees the sky or not."""
    if c >= 0:
        if seen:
            e = eg[lg[c], r]
            for k in range(3):
                kept[c, k] += e * colour[r, k]
    else:
        q = -c - 1
        w = ts[q]
        for k in range(3):
            cast[q, k] += w * colour[r, k]
            if seen:
                sampled[q, k] += w * colour[r, k]


@numba.njit(cache=True, inline="always")
def _block_codes(p0, p1, r, lg, jq, rank, off, smp, code):
    """Element r's rays of pixels p0..p1 into code (returns how many): pixels
    that keep r (its rank in their group's order under their kept count j),
    in pixel order, as c = q; then the pixels that sampled it, as c = -q - 1."""
    k = 0
    for q in range(p0, p1):
        if rank[lg[q], r] < jq[q]:
            code[k] = q
            k += 1
    for i in range(off[r], off[r + 1]):
        code[k] = -smp[i] - 1
        k += 1
    return k


@numba.njit(parallel=True, cache=True)
def _sky_packets(occluded16, scene, lg, jq, rank, tb, eg, cumd, ts, start, origins, normals, table, cls, straddle,
                 representative, colour, kept, sampled, cast, nrays):
    n = len(lg)
    n_el = table.shape[0]
    blocks = (n + TASK_PIXELS - 1) // TASK_PIXELS
    stride = coprime_stride(blocks, (97, 89, 83, 79, 73, 71, 67, 61, 59, 53))
    for t in numba.prange(blocks):
        # the threads take their share of blocks in this order: near and far
        # pixels (long and short rays) alike, not one half of the image each
        b = (t * stride) % blocks
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        off, smp = _block_samples(p0, p1, tb, cumd, ts, start, n_el)
        code = np.empty(p1 - p0 + len(smp), np.int32)
        pk, valid = new_packet()
        lane_r = np.empty(PACKET, np.int64)
        lane_c = np.empty(PACKET, np.int64)
        k = 0
        for r in range(n_el):
            m = _block_codes(p0, p1, r, lg, jq, rank, off, smp, code)
            nrays[b] += m
            for i in range(m + (PACKET if r == n_el - 1 else 0)):
                if i < m:
                    c = code[i]
                    q = c if c >= 0 else -c - 1
                    dx, dy, dz = element_direction(r, q, eg[lg[q], r], normals, table, cls, straddle, representative)
                    pk[k], pk[16 + k], pk[32 + k] = origins[q, 0], origins[q, 1], origins[q, 2]
                    pk[64 + k], pk[80 + k], pk[96 + k] = dx, dy, dz
                    lane_r[k], lane_c[k] = r, c
                    k += 1
                    if k < PACKET:
                        continue
                elif k == 0:
                    break
                trace_packet(occluded16, scene, pk, valid, k)
                for j in range(k):
                    _accumulate(lane_r[j], lane_c[j], pk[128 + j] >= np.float32(0.0), lg, eg, ts, colour, kept,
                                sampled, cast)
                k = 0


@numba.njit(parallel=True, cache=True)
def _block_counts(lg, jq, rank, tb, cumd, ts, start, n_el, out):
    n = len(lg)
    for b in numba.prange(len(out)):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        off, smp = _block_samples(p0, p1, tb, cumd, ts, start, n_el)
        out[b] = jq[p0:p1].sum() + len(smp)


@numba.njit(parallel=True, cache=True)
def _fill_rays(offsets, lg, jq, rank, tb, eg, cumd, ts, start, origins, normals, table, cls, straddle,
               representative, rays, ray_r, ray_c):
    n = len(lg)
    n_el = table.shape[0]
    for b in numba.prange(len(offsets) - 1):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        off, smp = _block_samples(p0, p1, tb, cumd, ts, start, n_el)
        code = np.empty(p1 - p0 + len(smp), np.int32)
        o = offsets[b]
        for r in range(n_el):
            m = _block_codes(p0, p1, r, lg, jq, rank, off, smp, code)
            for i in range(m):
                c = code[i]
                q = c if c >= 0 else -c - 1
                dx, dy, dz = element_direction(r, q, eg[lg[q], r], normals, table, cls, straddle, representative)
                rays[o, 0], rays[o, 1], rays[o, 2] = origins[q, 0], origins[q, 1], origins[q, 2]
                rays[o, 3], rays[o, 4], rays[o, 5] = dx, dy, dz
                ray_r[o], ray_c[o] = r, c
                o += 1


@numba.njit(cache=True)
def _accumulate_all(visible, ray_r, ray_c, lg, eg, ts, colour, kept, sampled, cast):
    for i in range(len(visible)):
        _accumulate(ray_r[i], ray_c[i], visible[i], lg, eg, ts, colour, kept, sampled, cast)


def group_tables(eg: np.ndarray, lg: np.ndarray, used: np.ndarray, colour: np.ndarray):
    """Tables for per-group E_i eg (G, n) float32, each pixel's group lg (N,)
    and kept count used (N,): srt (G, n) int32 and es (G, n) float32, the
    elements in descending E_i; all_rgb (G, 3) the unshadowed sky RGB; tb (N,)
    int64 each pixel's (group, kept count) plan and cumd (T, n + 1) float64
    the plan's running sum of dropped E_i (0 < E_i, not among the kept) in
    element order, from 0."""
    srt = np.argsort(-eg, axis=1, kind="stable").astype(np.int32)
    es = np.take_along_axis(eg, srt, axis=1).astype(np.float32)
    keys, tb = np.unique(lg * (eg.shape[1] + 1) + used, return_inverse=True)
    g_t, j_t = np.divmod(keys, eg.shape[1] + 1)
    thr_t = np.where(j_t > 0, es[g_t, np.maximum(j_t - 1, 0)], np.inf).astype(np.float32)
    e_t = eg[g_t]
    cumd = np.zeros((len(keys), eg.shape[1] + 1))
    np.cumsum(np.where(e_t < thr_t[:, None], e_t, 0.0), axis=1, dtype=np.float64, out=cumd[:, 1:])
    return srt, es, tb.ravel().astype(np.int64), cumd, eg.astype(np.float64) @ colour


def plan_groups(eg: np.ndarray, group: np.ndarray, weight: np.ndarray | None, mu: float,
                min_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(threshold (N,), used (N,)) by the LOD rule (skypoint.light.lod.plan_lod)
    from per-group E_i eg (G, n) and each pixel's group."""
    from skypoint.light.lod import plan_shared
    from skypoint.light.ray_kernels import plan_columns

    n = len(group)
    if weight is None:
        return np.zeros(n, np.float32), (eg > 0).sum(axis=1).astype(np.int32)[group]
    allowed = np.minimum(mu / np.maximum(np.asarray(weight, np.float64), 1e-30), 3e38).astype(np.float32)
    if len(eg) * 8 <= n:
        plan = plan_shared(eg, group, allowed, min_elements)
        return plan.threshold, plan.used
    return plan_columns(np.ascontiguousarray(eg[group].T), allowed, min_elements)


#: Pixels per chunk (each with its own group tables: G x elements x 16 bytes).
CHUNK_PIXELS = defaults.RAYCAST.still_chunk_pixels


def pooled_light(backend, surf, shape, lod: LodInputs | None, mu: float, alpha: float, pool: int,
                 min_elements: int | None = None, buffered: bool | None = None) -> tuple[Illuminance, dict]:
    """Sky and sun light at a still's pixels, the residual pooled over pool x pool pixels.

    backend: a skypoint.light.raycast.RaycastBackend (samples=1); surf: the
    frame's PixelHits; shape (h, w); lod: LodInputs per pixel (None: every
    element, nothing sampled); mu (lux x pixels), alpha (1/Omega_pixel);
    pool: K (odd; 1: each pixel's residual its own); buffered: rays through a
    buffer and RaycastVisibility.occluded (default: unless the ray engine is
    embree, whose packets are traced inside the compiled loop). Returns the
    Illuminance and counts {"rays": sky rays cast}.
    """
    from skypoint import defaults
    from skypoint.geometry.morton import morton_order
    from skypoint.light.raycast import offset_origins
    from skypoint.light.sampling import point_hash

    vb = backend
    if vb.samples != 1:
        raise InputError("--lod-pool needs one visibility sample per element (--samples 1)")
    min_elements = defaults.LOD.min_elements if min_elements is None else int(min_elements)
    if buffered is None:
        buffered = vb.rays.engine != "embree"
    n = len(surf.points)
    if n == 0:
        return Illuminance(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int32)), {"rays": 0}
    group, normals_g = normal_groups(surf.triangle, surf.normals)
    weight = None
    if lod is not None:
        from skypoint.light.lod import screen_weight

        weight = screen_weight(lod, alpha)
    h = point_hash(surf.points)
    start = interleaved_start(surf.rows, surf.cols, pool, (h >> np.uint32(8)).astype(np.float64) / 2**24)
    window = None
    m = np.ones(n)
    if lod is not None and pool > 1:
        window = Window(shape, surf.rows, surf.cols, group, normals_g, surf.points, surf.distance, surf.cos,
                        float(np.sqrt(1.0 / alpha)), pool)
        m = window.counts()

    order = morton_order(surf.points)
    order = order[vb.order(surf.points[order])]
    nn = normals_g[group[order]].astype(np.float32)
    origins = offset_origins(surf.points[order], nn)
    cls = (h[order] % np.uint32(vb.strata)).astype(np.int64)
    grp, st, mo = group[order], start[order], m[order]
    wo = None if weight is None else weight[order]
    colour = vb.colour.astype(np.float64)
    table = np.ascontiguousarray(vb.strata_dirs[0])
    kept, sampled, cast, dropped = (np.zeros((n, 3)) for _ in range(4))
    used = np.zeros(n, np.int32)
    total = np.zeros((n, 3))
    rays = 0
    for s0 in range(0, n, CHUNK_PIXELS):
        sl = slice(s0, s0 + CHUNK_PIXELS)
        ug, lg = np.unique(grp[sl], return_inverse=True)
        lg = lg.ravel().astype(np.int64)
        eg = np.maximum(normals_g[ug] @ vb.vectors.T, 0.0).astype(np.float32)       # (G, n) E_i
        thr, used[sl] = plan_groups(eg, lg, None if wo is None else wo[sl], mu, min_elements)
        ts = (thr * mo[sl]).astype(np.float32)
        srt, es, tb, cumd, all_rgb = group_tables(eg, lg, used[sl], colour)
        total[sl] = all_rgb[lg]
        jq = used[sl].astype(np.int64)
        _dropped(lg, jq, es, srt, colour, all_rgb, dropped[sl])
        rank = np.empty_like(srt)
        np.put_along_axis(rank, srt, np.arange(srt.shape[1], dtype=srt.dtype)[None, :], axis=1)
        plan = (lg, jq, rank, tb, cumd, ts, st[sl])
        geo = (origins[sl], nn[sl], table, cls[sl], vb.straddle, vb.representative)
        k_, s_, c_ = kept[sl], sampled[sl], cast[sl]
        blocks = (len(lg) + TASK_PIXELS - 1) // TASK_PIXELS
        if buffered:
            counts = np.zeros(blocks, np.int64)
            _block_counts(*plan, len(eg[0]), counts)
            offsets = np.concatenate([[0], np.cumsum(counts)])
            m_rays = int(offsets[-1])
            buf = vb.rays.buffer(m_rays)
            ray_r, ray_c = np.empty(m_rays, np.int32), np.empty(m_rays, np.int32)
            _fill_rays(offsets, lg, jq, rank, tb, eg, cumd, ts, st[sl], *geo, buf, ray_r, ray_c)
            visible = ~vb.rays.occluded(buf)
            _accumulate_all(visible, ray_r, ray_c, lg, eg, ts, colour, k_, s_, c_)
            rays += m_rays
        else:
            nrays = np.zeros(blocks, np.int64)
            _sky_packets(vb.rays.scene.occluded16, int(vb.rays.scene.scene), lg, jq, rank, tb, eg, cumd, ts,
                         st[sl], *geo, colour, k_, s_, c_, nrays)
            rays += int(nrays.sum())
    inv = np.empty(n, np.int64)
    inv[order] = np.arange(n)
    kept, sampled, cast, dropped, used = kept[inv], sampled[inv], cast[inv], dropped[inv], used[inv]
    if window is not None:
        # where a window cast no residual ray, the kept elements' visible fraction
        residual = window.pool(sampled, cast, dropped, kept, np.maximum(total[inv] - dropped, 0.0))
    else:
        residual = sampled
    sky_rgb = kept + residual
    sun_lux = np.zeros(n)
    if vb.sun is not None:
        lit = nn @ vb.sun.direction.astype(np.float32) > 0
        vis = vb.rays.sun(origins, vb.sun.direction, lit)
        cos = np.maximum(nn.astype(np.float64) @ vb.sun.direction, 0.0)
        sun_lux[order] = vb.sun.direct_normal_illuminance * cos * vis
    return Illuminance(sky_rgb @ REC709_LUMA, sun_lux, sky_rgb, used), {"rays": rays}
