"""The still's compiled sky-ray loops (skypoint/light/still_pooled.py): per
block of pixels, each element's rays, the kept ones and the sampled dropped
ones, traced in Embree packets inside the loop (cast_packets) or written to a
buffer for any ray engine (cast_buffered). A ray's code c says what it is:
c = q >= 0 a kept element of pixel q, c = -q - 1 a residual sample of pixel q.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.embree import PACKET, coprime_stride, lane_visible, new_packet, set_ray, trace_packet
from skypoint.light.ray_kernels import RayGeometry, element_direction

#: Pixels per task of the compiled loop: blocks of pixels in Morton /
#: stratum-class order (RaycastBackend.order), every element inside.
TASK_PIXELS = defaults.RAYCAST.still_task_pixels

PixelPlan = namedtuple("PixelPlan", ["group", "kept", "rank", "plan_of", "energy", "cumulative", "spacing", "start"])
PixelPlan.__doc__ = """What the loops cast at a chunk's M pixels (G groups of one normal, n elements).

group (M,) int64 each pixel's group; kept (M,) int64 its kept count j; rank
(G, n) int32 each element's place in its group's descending E_i; plan_of (M,)
int64 each pixel's (group, kept count) plan, a row of cumulative (T, n + 1)
float64, that plan's running sum of dropped E_i in element order from 0;
energy (G, n) float32 E_i (lux); spacing (M,) float32 the residual's sampling
spacing (lux); start (M,) float32 in [0, 1) where its sampling starts."""

PixelSums = namedtuple("PixelSums", ["kept", "sampled", "cast"])
PixelSums.__doc__ = """The loops' sums per pixel, each (M, 3) float64 RGB lux, added to:
kept the visible kept elements' E_i colour_i; sampled and cast the residual
samples' spacing times colour, the visible ones and all of them."""


@numba.njit(cache=True, inline="always")
def _emit(q, plan, count, code, write):
    """Pixel q's sampled dropped elements: systematic sampling, in element order,
    at plan.spacing[q] along its plan's running sum from start[q] * spacing[q]
    (thin_below's rule). Not write: count[r + 1] += 1 per sample of element r;
    write: code[count[r]] = q and count[r] += 1."""
    step = plan.spacing[q]
    cumulative = plan.cumulative
    row = plan.plan_of[q]
    n_el = cumulative.shape[1] - 1
    rest = cumulative[row, n_el]
    if step > 0.0 and rest > 0.0:
        u = plan.start[q] * step
        lo = 0
        while u < rest:
            hi = n_el - 1                   # the element whose share of the running sum holds u
            while lo < hi:
                mid = (lo + hi) // 2
                if cumulative[row, mid + 1] > u:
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
def _block_samples(p0, p1, plan, n_el):
    """The sampled dropped elements of pixels p0..p1 by element: (offsets
    (n_el + 1,), pixels): element r's samples are pixels[offsets[r]:offsets[r + 1]]."""
    count = np.zeros(n_el + 1, np.int64)
    dummy = np.empty(0, np.int32)
    for q in range(p0, p1):
        _emit(q, plan, count, dummy, False)
    for r in range(n_el):
        count[r + 1] += count[r]
    offsets = count.copy()
    pixels = np.empty(offsets[n_el], np.int32)
    for q in range(p0, p1):
        _emit(q, plan, count, pixels, True)
    return offsets, pixels


@numba.njit(cache=True, inline="always")
def _accumulate(r, c, seen, plan, colour, kept, sampled, cast):
    """Add the ray of code c towards element r, which sees the sky or not, to
    the sums (PixelSums' arrays: written through the namedtuple inside a
    parallel loop, numba loses the writes)."""
    if c >= 0:
        if seen:
            e = plan.energy[plan.group[c], r]
            for k in range(3):
                kept[c, k] += e * colour[r, k]
    else:
        q = -c - 1
        w = plan.spacing[q]
        for k in range(3):
            cast[q, k] += w * colour[r, k]
            if seen:
                sampled[q, k] += w * colour[r, k]


@numba.njit(cache=True, inline="always")
def _block_codes(p0, p1, r, plan, offsets, samples, code):
    """Element r's rays of pixels p0..p1 into code (returns how many): pixels
    that keep r (its rank in their group's order under their kept count j),
    in pixel order, as c = q; then the pixels that sampled it, as c = -q - 1."""
    k = 0
    for q in range(p0, p1):
        if plan.rank[plan.group[q], r] < plan.kept[q]:
            code[k] = q
            k += 1
    for i in range(offsets[r], offsets[r + 1]):
        code[k] = -samples[i] - 1
        k += 1
    return k


@numba.njit(cache=True, inline="always")
def _code_direction(r, c, plan, geometry):
    """(pixel q, its ray direction towards element r) of the ray of code c."""
    q = c if c >= 0 else -c - 1
    dx, dy, dz = element_direction(r, q, plan.energy[plan.group[q], r], geometry)
    return q, dx, dy, dz


@numba.njit(parallel=True, cache=True)
def _sky_packets(occluded16, scene, plan, geometry, colour, kept, sampled, cast, nrays):
    n = len(plan.group)
    n_el = geometry.table.shape[0]
    origins = geometry.origins
    blocks = (n + TASK_PIXELS - 1) // TASK_PIXELS
    stride = coprime_stride(blocks, (97, 89, 83, 79, 73, 71, 67, 61, 59, 53))
    for t in numba.prange(blocks):
        # the threads take their share of blocks in this order: near and far
        # pixels (long and short rays) alike, not one half of the image each
        b = (t * stride) % blocks
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        offsets, samples = _block_samples(p0, p1, plan, n_el)
        code = np.empty(p1 - p0 + len(samples), np.int32)
        pk, valid = new_packet()
        lane_r = np.empty(PACKET, np.int64)
        lane_c = np.empty(PACKET, np.int64)
        k = 0
        for r in range(n_el):
            m = _block_codes(p0, p1, r, plan, offsets, samples, code)
            nrays[b] += m
            for i in range(m + (PACKET if r == n_el - 1 else 0)):
                if i < m:
                    c = code[i]
                    q, dx, dy, dz = _code_direction(r, c, plan, geometry)
                    set_ray(pk, k, origins[q, 0], origins[q, 1], origins[q, 2], dx, dy, dz)
                    lane_r[k], lane_c[k] = r, c
                    k += 1
                    if k < PACKET:
                        continue
                elif k == 0:
                    break
                trace_packet(occluded16, scene, pk, valid, k)
                for j in range(k):
                    _accumulate(lane_r[j], lane_c[j], lane_visible(pk, j), plan, colour, kept, sampled, cast)
                k = 0


@numba.njit(parallel=True, cache=True)
def _block_counts(plan, n_el, out):
    n = len(plan.group)
    for b in numba.prange(len(out)):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        offsets, samples = _block_samples(p0, p1, plan, n_el)
        out[b] = plan.kept[p0:p1].sum() + len(samples)


@numba.njit(parallel=True, cache=True)
def _fill_rays(block_offsets, plan, geometry, rays, ray_r, ray_c):
    n = len(plan.group)
    n_el = geometry.table.shape[0]
    origins = geometry.origins
    for b in numba.prange(len(block_offsets) - 1):
        p0, p1 = b * TASK_PIXELS, min(n, (b + 1) * TASK_PIXELS)
        offsets, samples = _block_samples(p0, p1, plan, n_el)
        code = np.empty(p1 - p0 + len(samples), np.int32)
        o = block_offsets[b]
        for r in range(n_el):
            m = _block_codes(p0, p1, r, plan, offsets, samples, code)
            for i in range(m):
                c = code[i]
                q, dx, dy, dz = _code_direction(r, c, plan, geometry)
                rays[o, 0], rays[o, 1], rays[o, 2] = origins[q, 0], origins[q, 1], origins[q, 2]
                rays[o, 3], rays[o, 4], rays[o, 5] = dx, dy, dz
                ray_r[o], ray_c[o] = r, c
                o += 1


@numba.njit(cache=True)
def _accumulate_all(visible, ray_r, ray_c, plan, colour, kept, sampled, cast):
    for i in range(len(visible)):
        _accumulate(ray_r[i], ray_c[i], visible[i], plan, colour, kept, sampled, cast)


def _blocks(plan: PixelPlan) -> int:
    return (len(plan.group) + TASK_PIXELS - 1) // TASK_PIXELS


def cast_packets(embree_scene, plan: PixelPlan, geometry: RayGeometry, colour: np.ndarray, sums: PixelSums) -> int:
    """Cast a chunk's sky rays through Embree packets inside the loop, adding
    to sums; colour (n, 3) float64. Returns the number of rays."""
    nrays = np.zeros(_blocks(plan), np.int64)
    _sky_packets(embree_scene.occluded16, int(embree_scene.scene), plan, geometry, colour, *sums, nrays)
    return int(nrays.sum())


def cast_buffered(rays, plan: PixelPlan, geometry: RayGeometry, colour: np.ndarray, sums: PixelSums) -> int:
    """cast_packets' rays through a buffer and a ray engine's occluded
    (skypoint/light/rays.py). Returns the number of rays."""
    counts = np.zeros(_blocks(plan), np.int64)
    _block_counts(plan, plan.energy.shape[1], counts)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    m_rays = int(offsets[-1])
    buffer = rays.buffer(m_rays)
    ray_r, ray_c = np.empty(m_rays, np.int32), np.empty(m_rays, np.int32)
    _fill_rays(offsets, plan, geometry, buffer, ray_r, ray_c)
    _accumulate_all(~rays.occluded(buffer), ray_r, ray_c, plan, colour, *sums)
    return m_rays
