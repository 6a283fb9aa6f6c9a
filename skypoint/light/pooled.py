"""The pooled LOD residual (raycast, the default with one ray per element):
neighbouring points of one plane share the visible fraction of the sky
elements LOD drops (paper §3.3 keeps each point's brightest elements).

A point samples its dropped elements `sparsity` times more sparsely than the
sampled residual and takes R_p * sum_q D_q / sum_q C_q over its window of
defaults.LOD.pool_window same-plane points (biweight within defaults.LOD.pool_reach_m): C_q the
light q's sampled rays would bring unshadowed, D_q what the visible ones
bring. Points with too little window, or whose own residual rays all missed
the sky, are evaluated again with the sampled residual. With Embree one
compiled loop (pooled_cast) does a chunk's whole evaluation in packets.
See docs/lod.md#pooled.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.embree import PACKET, lane_visible, new_packet, set_ray, trace_packet
from skypoint.light.ray_kernels import RayGeometry, element_direction

#: Points per task of pooled_cast: a task loops over every element for its
#: points, so the per-point sums and sampling states stay private to it.
#: An element's rays of one task fill packets of 16 but the last, so larger
#: tasks leave fewer part-empty packets. The values do not depend on it: each
#: point's sums run over the elements in the same order.
CAST_BLOCK = 4096


@numba.njit(cache=True)
def _flush(occluded16, scene, pk, valid, k, lane, weight, kept_lane, y, vis, dim, c0, c1, c2):
    """Trace k lanes; add each visible one's weight to vis (kept, RGB) or dim (sampled, luminance)."""
    trace_packet(occluded16, scene, pk, valid, k)
    for j in range(k):
        if lane_visible(pk, j):
            q = lane[j]
            if kept_lane[j]:
                vis[q, 0] += weight[j] * c0
                vis[q, 1] += weight[j] * c1
                vis[q, 2] += weight[j] * c2
            else:
                dim[q] += weight[j] * y


@numba.njit(parallel=True, cache=True)
def _pooled_cast(occluded16, scene, vectors, colour, luma, geometry, thr, start, sparsity, out_kept, out_vis, out_dim,
                 out_cast):
    origins, normals = geometry.origins, geometry.normals
    n = len(origins)
    n_el = len(vectors)
    blocks = (n + CAST_BLOCK - 1) // CAST_BLOCK
    for blk in numba.prange(blocks):
        p0, p1 = blk * CAST_BLOCK, min(n, (blk + 1) * CAST_BLOCK)
        m = p1 - p0
        kept = np.zeros((m, 3))
        vis = np.zeros((m, 3))
        dim = np.zeros(m)
        cast = np.zeros(m)
        acc = np.empty(m, np.float32)
        step = np.empty(m, np.float32)
        for q in range(m):
            acc[q] = start[p0 + q]
            t = thr[p0 + q]
            step[q] = np.float32(1.0) / (sparsity * t) if t > 0.0 else np.float32(0.0)
        pk, valid = new_packet()
        lane = np.empty(PACKET, np.int64)
        weight = np.empty(PACKET, np.float32)
        kept_lane = np.empty(PACKET, np.bool_)
        for r in range(n_el):
            vx, vy, vz = vectors[r, 0], vectors[r, 1], vectors[r, 2]
            c0, c1, c2, y = colour[r, 0], colour[r, 1], colour[r, 2], luma[r]
            k = 0
            for q in range(m):
                p = p0 + q
                e = max(np.float32(0.0), normals[p, 0] * vx + normals[p, 1] * vy + normals[p, 2] * vz)
                if e == 0.0:
                    continue
                t = thr[p]
                if e >= t:                  # kept: counts its E_i
                    kept[q, 0] += e * c0
                    kept[q, 1] += e * c1
                    kept[q, 2] += e * c2
                    weight[k], kept_lane[k] = e, True
                else:                       # dropped: sampled with probability E_i / (sparsity * t)
                    x = acc[q] + e * step[q]
                    if x < 1.0:
                        acc[q] = x
                        continue
                    acc[q] = x - np.float32(1.0)
                    weight[k], kept_lane[k] = sparsity * t, False
                    cast[q] += sparsity * t * y
                dx, dy, dz = element_direction(r, p, e, geometry)
                set_ray(pk, k, origins[p, 0], origins[p, 1], origins[p, 2], dx, dy, dz)
                lane[k] = q
                k += 1
                if k == PACKET:
                    _flush(occluded16, scene, pk, valid, k, lane, weight, kept_lane, y, vis, dim, c0, c1, c2)
                    k = 0
            if k > 0:
                _flush(occluded16, scene, pk, valid, k, lane, weight, kept_lane, y, vis, dim, c0, c1, c2)
        out_kept[p0:p1] = kept
        out_vis[p0:p1] = vis
        out_dim[p0:p1] = dim
        out_cast[p0:p1] = cast


@numba.njit(parallel=True, cache=True)
def _unshadowed_sums(normals, vectors, colour, out):
    """out (U, 3) += sum_i max(0, n_u . v_i) colour_i over the elements, per
    normal (U, 3), in _pooled_cast's arithmetic (float32 E_i, float64 sums)."""
    for u in numba.prange(len(normals)):
        for r in range(len(vectors)):
            e = max(np.float32(0.0), normals[u, 0] * vectors[r, 0] + normals[u, 1] * vectors[r, 1]
                    + normals[u, 2] * vectors[r, 2])
            out[u, 0] += e * colour[r, 0]
            out[u, 1] += e * colour[r, 1]
            out[u, 2] += e * colour[r, 2]


def pooled_cast(embree_scene, vectors: np.ndarray, colour: np.ndarray, luma: np.ndarray, geometry: RayGeometry,
                thr: np.ndarray, start: np.ndarray, sparsity: float):
    """One chunk's sky sums with the sampled residual, cast through Embree packets.

    vectors (n, 3) v_i, colour (n, 3), luma (n,) the colours' luminance;
    geometry: the chunk's rays (ray_kernels.ray_geometry); thr (N,) the kept
    threshold, start (N,) the sampling starts in [0, 1). Returns float64
    (all (N, 3) sum of E_i colour_i, kept (N, 3) the same over E_i >= thr,
    vis (N, 3) the visible kept, dim (N,) the visible sampled luminance, each
    sampled ray counting sparsity * thr, cast (N,) the same for every sampled ray).
    """
    from skypoint.light.lod import unique_rows

    n = len(geometry.origins)
    v32, c32 = np.ascontiguousarray(vectors, np.float32), np.ascontiguousarray(colour, np.float32)
    out = (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n))
    _pooled_cast(embree_scene.occluded16, int(embree_scene.scene), v32, c32, np.ascontiguousarray(luma, np.float32),
                 geometry, np.asarray(thr, np.float32), np.asarray(start, np.float32), np.float32(sparsity), *out)
    # the unshadowed sum depends on the normal alone: once per plane
    # orientation, not per point
    uniq, _, inverse = unique_rows(geometry.normals)
    all_u = np.zeros((len(uniq), 3))
    _unshadowed_sums(np.ascontiguousarray(uniq, np.float32), v32, c32, all_u)
    return (all_u[inverse],) + out


# reassociation only: no "no infinities" flag, tol may be inf
@numba.njit(parallel=True, fastmath={"reassoc", "nsz", "contract"}, cache=True)
def _window_sums(key, pos, num, den, guide, tol, half, reach2, kernel, out_num, out_den, out_count):
    """Over points sorted by (key, Morton rank): the sums of num and den over
    the window of each point that shares its key, lies within reach and has a
    guide value within tol of its own, each weighted by (1 - r^2 / reach^2)^2
    with kernel, else 1."""
    n = len(key)
    start = np.empty(n, np.int64)       # first index of each point's key run
    for a in range(n):
        start[a] = start[a - 1] if a > 0 and key[a] == key[a - 1] else a
    stop = np.empty(n, np.int64)        # one past the last
    for a in range(n - 1, -1, -1):
        stop[a] = stop[a + 1] if a < n - 1 and key[a] == key[a + 1] else a + 1
    inv_r2 = 1.0 / reach2 if kernel and reach2 > 0.0 else 0.0
    for a in numba.prange(n):
        x, y, z, g = pos[a, 0], pos[a, 1], pos[a, 2], guide[a]
        sn, sd, c = 0.0, 0.0, 0.0
        for b in range(max(start[a], a - half), min(stop[a], a + half + 1)):
            dx, dy, dz = pos[b, 0] - x, pos[b, 1] - y, pos[b, 2] - z
            r2 = dx * dx + dy * dy + dz * dz
            # branch-free (a select, not a jump) so that the loop vectorises;
            # the sums reassociated (fastmath) within rounding
            u = 1.0 - r2 * inv_r2
            w = u * u if (r2 <= reach2) & (abs(guide[b] - g) <= tol) else 0.0
            sn += w * num[b]
            sd += w * den[b]
            c += w
        out_num[a] = sn
        out_den[a] = sd
        out_count[a] = c


def plane_key(normals: np.ndarray) -> np.ndarray:
    """(N,) int64: points of one plane orientation (normals within ~0.01) share a key."""
    q = np.round(np.asarray(normals, np.float64) * 100).astype(np.int64) + 128
    return q[:, 0] + 256 * q[:, 1] + 65536 * q[:, 2]


def window_starts(normals: np.ndarray, rank: np.ndarray | None = None) -> np.ndarray:
    """(N,) float32 in [0, 1): each point's sampling start for its dropped
    elements, frac(k / golden ratio) at its place k in the windows' (plane
    orientation, Morton) order. A point of one plane orientation samples
    element i iff its start lies in an arc of length ~E_i / (sparsity * thr)
    of the circle, so starts spread evenly along the window stratify which
    of its points sample each element: a window of W points samples element
    i close to W times that, not a binomial draw of it (hashed starts err
    more for the same rays: docs/lod.md#pooled). Independent of the stratum
    class, so an element's strata are not tied to which points fire on it.
    rank: (N,) the points' Morton order (their order as given when None)."""
    n = len(normals)
    rank = np.arange(n) if rank is None else np.asarray(rank)
    order = np.lexsort((rank, plane_key(normals)))
    place = np.empty(n, np.float64)
    place[order] = np.arange(n)
    return np.minimum(np.mod(place * 0.6180339887498949, 1.0), 0.99999994).astype(np.float32)


def window_sums(points: np.ndarray, normals: np.ndarray, num: np.ndarray, den: np.ndarray, window: int,
                reach: float, rank: np.ndarray | None = None, guide: np.ndarray | None = None,
                tolerance: float = np.inf, kernel: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """((N,), (N,), (N,)) sums of num and den (N,), and of the weights,
    over each point's window: the `window` points around it in (plane
    orientation, Morton) order that share its orientation, lie within
    `reach` m of it and, with guide (N,), have a guide value within
    `tolerance` of its own (itself included). With kernel each point weighs
    (1 - r^2 / reach^2)^2 at r m from it (the biweight: half at 0.54 reach,
    no exp in the inner loop), else 1 (the weight sum is then the number of
    points). rank: (N,) the points' order along a Morton curve (computed
    when None)."""
    from skypoint.geometry.morton import morton_order

    n = len(points)
    if n == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    key = plane_key(normals)
    if rank is None:
        rank = np.empty(n, np.int64)
        rank[morton_order(np.asarray(points, np.float64))] = np.arange(n)
    order = np.lexsort((rank, key))
    local = np.asarray(points, np.float64)[order]
    local = (local - local[0]).astype(np.float32)      # float32 near the origin (city coordinates)
    g = np.zeros(n) if guide is None else np.asarray(guide, np.float64)[order]
    sn, sd, sc = np.empty(n), np.empty(n), np.empty(n)
    _window_sums(key[order], local, np.asarray(num, np.float64)[order], np.asarray(den, np.float64)[order],
                 g, float(tolerance), int(window) // 2, float(reach) ** 2, bool(kernel), sn, sd, sc)
    out_num, out_den, out_count = np.empty(n), np.empty(n), np.empty(n)
    out_num[order], out_den[order], out_count[order] = sn, sd, sc
    return out_num, out_den, out_count


def pooled_fraction(points: np.ndarray, normals: np.ndarray, visible: np.ndarray, cast: np.ndarray,
                    window: int, reach: float, rank: np.ndarray | None = None, guide: np.ndarray | None = None,
                    tolerance: float = np.inf, kernel: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """((N,) visible fraction of each point's residual, pooled over its window,
    (N,) the weight it pooled: the number of points without kernel)
    (window_sums; guide: e.g. the visible
    fraction of each point's kept elements, so a point in a shade its
    neighbours are not in pools only with the shaded ones): sum of visible
    D_q over sum of cast C_q (N,) lux; NaN where the window cast no residual
    ray (the caller chooses)."""
    num, den, count = window_sums(points, normals, visible, cast, window, reach, rank, guide, tolerance, kernel)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan), count


def sample_at_point(weight: np.ndarray, visible: np.ndarray, cast: np.ndarray,
                    min_weight: float = defaults.LOD.pool_min_neighbours) -> np.ndarray:
    """(N,) bool: the points the pooled estimate does not serve, to be cast
    again with the sampled residual: those whose window weighs less than
    min_weight points (weight (N,), pooled_fraction's), and those none of
    whose own residual rays saw the sky (visible (N,) 0 where cast (N,) > 0).
    Such a point is in a dark corner (an arcade's back, a gap's floor) or
    beside one: its neighbours' fraction, a few per cent, would be its whole
    sky many times over (few points, but much of the error: docs/lod.md#pooled)."""
    return (np.asarray(weight) < min_weight) | ((np.asarray(cast) > 0) & (np.asarray(visible) == 0))
