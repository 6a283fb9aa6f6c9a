"""Still-image LOD with a pooled residual (raycast): `skypoint render --lod-pool K`.

The LOD rule is the paper's (§3.3) and the point database's: at pixel p the
top j_p elements with R_sp(j) = alpha R_p(j) M_p / d_p^2 < mu (lux x pixels)
are cast one ray each, exactly as without LOD. What changes is the residual
R_p, the light of the dropped elements: the paper draws it as ambient (no
shadowing at all), the database samples it per point (each dropped element
with probability E_i / E_thr, unbiased, LOD_MIN_ELEMENTS rays and more). In
a still image neighbouring pixels of one plane are centimetres apart and see
almost the same dim sky, so here the residual's *shadowing* is shared:

* each pixel samples its dropped elements with probability E_i / T_p, with
  T_p = m_p E_thr(p) and m_p the pixels of p's plane (same normal, same
  plane offset) in the K x K window around p; a sampled element that is
  visible counts T_p. The start of each pixel's systematic sampling is
  interleaved over the K x K tile (Keller & Heidrich's interleaved sampling),
  so the window's pixels sample different elements and together cast about
  as many residual rays as one pixel did at E_thr;
* the residual at p is its unshadowed residual U_p times the visible
  fraction of the residual pooled over that window:
  R_p ~= U_p * sum_q D_q / sum_q U_q (per RGB channel, q over the window's
  pixels of p's plane, D_q the sampled visible residual at q).

The estimate is the residual's visibility box-filtered over K x K pixels of
one plane: no bias where that visibility is smooth (dim sky, soft shadows),
a blur of at most K pixels where a dim element's shadow edge crosses the
window; its error, like the paper's ambient term's, is bounded by R_p and so
by mu per pixel. The bright elements (and the sun) stay per pixel. K = 1 is
not pooling: the engine's own sampled residual is used (render_frame).

The rays are built and traced in one compiled loop per block of pixels
(Embree packets, skypoint/light/embree.py), from per-plane-normal tables of
E_i instead of a dense (elements x pixels) array; the open3d engine takes a
dense path with the same rays (tests check both agree).
"""
from __future__ import annotations

import numpy as np

from skypoint.errors import InputError
from skypoint.jit import numba
from skypoint.light.embree import PACKET, _new_packet, _trace_packet
from skypoint.light.result import Illuminance, LodInputs

#: Rec.709 luminance weights (as skypoint.light.illuminance.LUMA).
LUMA = np.array([0.2126, 0.7152, 0.0722])
#: Pixels per task of the compiled loop: tasks are blocks of pixels in
#: Morton / stratum-class order (RaycastBackend.order), every element inside.
TASK_PIXELS = 1024
#: Two pixels share a plane when their normals are equal and their plane
#: offsets n.x differ by under PLANE_TOL_M + PLANE_TOL_REL * distance (m).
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


@numba.njit(parallel=True, cache=True)
def _window_counts(label, offset, tol, radius, out):
    h, w = label.shape
    for y in numba.prange(h):
        for x in range(w):
            g = label[y, x]
            if g < 0:
                continue
            c = 0
            for yy in range(max(0, y - radius), min(h, y + radius + 1)):
                for xx in range(max(0, x - radius), min(w, x + radius + 1)):
                    if label[yy, xx] == g and abs(offset[yy, xx] - offset[y, x]) <= tol[y, x]:
                        c += 1
            out[y, x] = c


@numba.njit(parallel=True, cache=True)
def _pool(label, offset, tol, radius, seen, cast, dropped, kept, kept_all, out):
    h, w = label.shape
    for y in numba.prange(h):
        for x in range(w):
            g = label[y, x]
            if g < 0:
                continue
            sd = np.zeros(3)
            sc = np.zeros(3)
            for yy in range(max(0, y - radius), min(h, y + radius + 1)):
                for xx in range(max(0, x - radius), min(w, x + radius + 1)):
                    if label[yy, xx] == g and abs(offset[yy, xx] - offset[y, x]) <= tol[y, x]:
                        for c in range(3):
                            sd[c] += seen[yy, xx, c]
                            sc[c] += cast[yy, xx, c]
            for c in range(3):
                if sc[c] > 0.0:
                    f = sd[c] / sc[c]
                elif kept_all[y, x, c] > 0.0:
                    f = kept[y, x, c] / kept_all[y, x, c]
                else:
                    f = 1.0
                out[y, x, c] = dropped[y, x, c] * f


class Window:
    """The K x K same-plane neighbourhoods of an image's pixels."""

    def __init__(self, shape, rows, cols, group, normals_g, points, distance, pool: int):
        self.shape, self.rows, self.cols, self.radius = shape, rows, cols, (pool - 1) // 2
        self.label = np.full(shape, -1, np.int64)
        self.label[rows, cols] = group
        self.offset = np.zeros(shape)
        self.offset[rows, cols] = np.einsum("ij,ij->i", normals_g[group].astype(np.float64), points)
        self.tol = np.zeros(shape)
        self.tol[rows, cols] = PLANE_TOL_M + PLANE_TOL_REL * np.asarray(distance, np.float64)

    def counts(self) -> np.ndarray:
        """(N,) int64 m_p: pixels of p's plane in its window (itself included)."""
        out = np.zeros(self.shape, np.int64)
        _window_counts(self.label, self.offset, self.tol, self.radius, out)
        return out[self.rows, self.cols]

    def pool(self, seen, cast, dropped, kept, kept_all) -> np.ndarray:
        """(N, 3) the residual: dropped_p (its unshadowed dropped RGB) times the
        visible fraction of the residual rays cast in p's window, sum seen / sum
        cast (per channel); a window without one takes p's kept elements'
        visible fraction kept / kept_all. Arguments (N, 3) per pixel."""
        h, w = self.shape
        img = []
        for a in (seen, cast, dropped, kept, kept_all):
            im = np.zeros((h, w, 3))
            im[self.rows, self.cols] = a
            img.append(im)
        out = np.zeros((h, w, 3))
        _pool(self.label, self.offset, self.tol, self.radius, *img, out)
        return out[self.rows, self.cols]


def interleaved_start(rows, cols, pool: int, jitter: np.ndarray) -> np.ndarray:
    """(N,) float32 in [0, 1): where each pixel's systematic sampling starts,
    (phase + jitter) / K^2 with the phase the pixel's place in its K x K tile
    (a fixed scramble), so a window's pixels start in different strata."""
    k2 = pool * pool
    perm = np.random.default_rng(11).permutation(k2)
    phase = perm[(np.asarray(rows) % pool) * pool + np.asarray(cols) % pool]
    return ((phase + np.asarray(jitter, np.float64)) / k2).astype(np.float32)


@numba.njit(cache=True)
def _emit(q, g, j, t, eg, es, srt, cumd, ts, start, colour, all_rgb, ent_r, ent_q, ent_e, ent_w, k, write, dropped):
    """Pixel q's rays: the j kept elements (the first of its group g's
    descending order), then its dropped ones sampled systematically, in
    element order, at spacing ts[q] along their running sum cumd[t] from
    start[q] * ts[q] (thin_below's rule at threshold ts). Writes entries from k
    on and dropped[q] (the unshadowed dropped RGB) when write; returns the new k."""
    k0, k1, k2 = 0.0, 0.0, 0.0
    for i in range(j):
        r = srt[g, i]
        if write:
            e = es[g, i]
            ent_r[k], ent_q[k], ent_e[k], ent_w[k] = r, q, e, e
            k0 += e * colour[r, 0]
            k1 += e * colour[r, 1]
            k2 += e * colour[r, 2]
        k += 1
    if write:
        dropped[q, 0] = max(all_rgb[g, 0] - k0, 0.0)
        dropped[q, 1] = max(all_rgb[g, 1] - k1, 0.0)
        dropped[q, 2] = max(all_rgb[g, 2] - k2, 0.0)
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
                ent_r[k], ent_q[k], ent_e[k], ent_w[k] = lo, q, eg[g, lo], -step
            k += 1
            u += step
    return k


@numba.njit(cache=True)
def _block_entries(p0, p1, lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb, dropped, n_el):
    """The rays of pixels p0..p1 sorted by element (pixel order kept inside an
    element): (element, pixel, E_i, weight) arrays; weight < 0 marks a sampled
    dropped element that counts -weight."""
    dummy_i = np.empty(0, np.int32)
    dummy_f = np.empty(0, np.float32)
    m = 0
    for q in range(p0, p1):
        m = _emit(q, lg[q], jq[q], tb[q], eg, es, srt, cumd, ts, start, colour, all_rgb, dummy_i, dummy_i,
                  dummy_f, dummy_f, m, False, dropped)
    r_, q_ = np.empty(m, np.int32), np.empty(m, np.int32)
    e_, w_ = np.empty(m, np.float32), np.empty(m, np.float32)
    k = 0
    for q in range(p0, p1):
        k = _emit(q, lg[q], jq[q], tb[q], eg, es, srt, cumd, ts, start, colour, all_rgb, r_, q_, e_, w_, k, True,
                  dropped)
    count = np.zeros(n_el + 1, np.int64)
    for i in range(m):
        count[r_[i] + 1] += 1
    for r in range(n_el):
        count[r + 1] += count[r]
    sr, sq = np.empty(m, np.int32), np.empty(m, np.int32)
    se, sw = np.empty(m, np.float32), np.empty(m, np.float32)
    for i in range(m):                      # counting sort by element, stable
        d = count[r_[i]]
        count[r_[i]] += 1
        sr[d], sq[d], se[d], sw[d] = r_[i], q_[i], e_[i], w_[i]
    return sr, sq, se, sw


@numba.njit(cache=True)
def _ray(r, q, e, origins, normals, table, cls, straddle, representative):
    """Direction of pixel q's ray towards element r (the raycast backend's)."""
    c = cls[q] % table.shape[1]
    dx, dy, dz = table[r, c, 0], table[r, c, 1], table[r, c, 2]
    if e < straddle[r] and dx * normals[q, 0] + dy * normals[q, 1] + dz * normals[q, 2] <= 0.0:
        dx, dy, dz = representative[r, 0], representative[r, 1], representative[r, 2]
    return dx, dy, dz


@numba.njit(cache=True)
def _accumulate(r, q, w, seen, colour, kept, sampled, cast):
    """Add ray (r, q) of weight w (< 0: a sampled dropped element) that sees the sky or not."""
    if w >= 0.0:
        if seen:
            for c in range(3):
                kept[q, c] += w * colour[r, c]
    else:
        for c in range(3):
            cast[q, c] -= w * colour[r, c]
            if seen:
                sampled[q, c] -= w * colour[r, c]


@numba.njit(parallel=True, cache=True)
def _sky_packets(occluded16, scene, lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb, origins, normals,
                 table, cls, straddle, representative, kept, sampled, cast, dropped, nrays):
    n = len(lg)
    n_el = table.shape[0]
    blocks = (n + TASK_PIXELS - 1) // TASK_PIXELS
    for b in numba.prange(blocks):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        sr, sq, se, sw = _block_entries(p0, p1, lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb,
                                        dropped, n_el)
        pk, valid = _new_packet()
        m = len(sr)
        nrays[b] = m
        for first in range(0, m, PACKET):
            k = min(PACKET, m - first)
            for j in range(k):
                i = first + j
                q = sq[i]
                dx, dy, dz = _ray(sr[i], q, se[i], origins, normals, table, cls, straddle, representative)
                pk[j], pk[16 + j], pk[32 + j] = origins[q, 0], origins[q, 1], origins[q, 2]
                pk[64 + j], pk[80 + j], pk[96 + j] = dx, dy, dz
            _trace_packet(occluded16, scene, pk, valid, k)
            for j in range(k):
                i = first + j
                _accumulate(sr[i], sq[i], sw[i], pk[128 + j] >= np.float32(0.0), colour, kept, sampled, cast)


@numba.njit(parallel=True, cache=True)
def _block_counts(lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb, dropped, out):
    n = len(lg)
    dummy_i = np.empty(0, np.int32)
    dummy_f = np.empty(0, np.float32)
    for b in numba.prange(len(out)):
        m = 0
        for q in range(b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)):
            m = _emit(q, lg[q], jq[q], tb[q], eg, es, srt, cumd, ts, start, colour, all_rgb, dummy_i, dummy_i,
                      dummy_f, dummy_f, m, False, dropped)
        out[b] = m


@numba.njit(parallel=True, cache=True)
def _fill_rays(offsets, lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb, origins, normals, table, cls,
               straddle, representative, dropped, rays, ray_r, ray_q, ray_w):
    n = len(lg)
    n_el = table.shape[0]
    for b in numba.prange(len(offsets) - 1):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        sr, sq, se, sw = _block_entries(p0, p1, lg, jq, tb, eg, es, srt, cumd, ts, start, colour, all_rgb,
                                        dropped, n_el)
        o = offsets[b]
        for i in range(len(sr)):
            q = sq[i]
            dx, dy, dz = _ray(sr[i], q, se[i], origins, normals, table, cls, straddle, representative)
            rays[o + i, 0], rays[o + i, 1], rays[o + i, 2] = origins[q, 0], origins[q, 1], origins[q, 2]
            rays[o + i, 3], rays[o + i, 4], rays[o + i, 5] = dx, dy, dz
            ray_r[o + i], ray_q[o + i], ray_w[o + i] = sr[i], q, sw[i]


@numba.njit(cache=True)
def _accumulate_all(visible, ray_r, ray_q, ray_w, colour, kept, sampled, cast):
    for i in range(len(visible)):
        _accumulate(ray_r[i], ray_q[i], ray_w[i], visible[i], colour, kept, sampled, cast)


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
    from skypoint.light.lod import _plan_shared
    from skypoint.light.ray_kernels import plan_columns

    n = len(group)
    if weight is None:
        return np.zeros(n, np.float32), (eg > 0).sum(axis=1).astype(np.int32)[group]
    allowed = np.minimum(mu / np.maximum(np.asarray(weight, np.float64), 1e-30), 3e38).astype(np.float32)
    if len(eg) * 8 <= n:
        plan = _plan_shared(eg, group, allowed, min_elements)
        return plan.threshold, plan.used
    return plan_columns(np.ascontiguousarray(eg[group].T), allowed, min_elements)


#: Pixels per chunk (each with its own group tables: G x elements x 16 bytes).
CHUNK_PIXELS = 16384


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
    from skypoint.light.illuminance import morton_order
    from skypoint.light.raycast import offset_origins
    from skypoint.light.sampling import point_hash

    vb = backend
    if vb.samples != 1:
        raise InputError("--lod-pool needs one visibility sample per element (--samples 1)")
    min_elements = defaults.LOD_MIN_ELEMENTS if min_elements is None else int(min_elements)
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
        window = Window(shape, surf.rows, surf.cols, group, normals_g, surf.points, surf.distance, pool)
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
        args = (lg, used[sl].astype(np.int64), tb, eg, es, srt, cumd, ts, st[sl], colour, all_rgb)
        geo = (origins[sl], nn[sl], table, cls[sl], vb.straddle, vb.representative)
        k_, s_, c_, d_ = kept[sl], sampled[sl], cast[sl], dropped[sl]
        if buffered:
            counts = np.zeros((len(lg) + TASK_PIXELS - 1) // TASK_PIXELS, np.int64)
            _block_counts(*args, d_, counts)
            offsets = np.concatenate([[0], np.cumsum(counts)])
            m_rays = int(offsets[-1])
            buf = vb.rays.buffer(m_rays)
            ray_r, ray_q, ray_w = (np.empty(m_rays, t) for t in (np.int32, np.int32, np.float32))
            _fill_rays(offsets, *args, *geo, d_, buf, ray_r, ray_q, ray_w)
            visible = ~vb.rays.occluded(buf)
            _accumulate_all(visible, ray_r, ray_q, ray_w, colour, k_, s_, c_)
            rays += m_rays
        else:
            nrays = np.zeros((len(lg) + TASK_PIXELS - 1) // TASK_PIXELS, np.int64)
            _sky_packets(vb.rays.scene._occluded16, int(vb.rays.scene.scene), *args, *geo, k_, s_, c_, d_, nrays)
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
    return Illuminance(sky_rgb @ LUMA, sun_lux, sky_rgb, used), {"rays": rays}
