"""Still-image light with the LOD residual pooled in image space (raycast):
`skypoint render --lod-pool K`.

The LOD rule is the paper's (§3.3): pixel p keeps its top elements, one ray
each. Its residual (the dropped elements' light) is its unshadowed residual
times the visible fraction pooled over the pixels of its plane in the K x K
window around it (skypoint/light/still_window.py), sampled with interleaved
starts. K = 1 does not pool (the engine's estimator). The rays are cast by
compiled loops (skypoint/light/still_rays.py) from per-normal tables
(skypoint/light/still_groups.py). See docs/lod.md#pooled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.light.ray_kernels import ray_geometry
from skypoint.light.result import Illuminance, LodInputs
from skypoint.light.still_groups import dropped_rgb, group_tables, normal_groups, plan_groups
from skypoint.light.still_rays import PixelPlan, PixelSums, cast_buffered, cast_packets
from skypoint.light.still_window import Window, interleaved_start

#: Pixels per chunk (each with its own group tables: G x elements x 16 bytes).
CHUNK_PIXELS = defaults.RAYCAST.still_chunk_pixels


def check_pool(pool: int) -> int:
    """The window side K: an odd integer >= 1."""
    if int(pool) != pool or pool < 1 or pool % 2 == 0:
        raise InputError(f"--lod-pool must be an odd number of pixels >= 1, got {pool}")
    return int(pool)


@dataclass(frozen=True)
class _Pixels:
    """A still's N pixels in cast order (Morton, then RaycastBackend.order).

    order: (N,) int64 the pixels' indices; group: (N,) int64 their normal
    group; normals, origins: (N, 3) float32; cls: (N,) int64 stratum class;
    start: (N,) float32 sampling start; neighbours: (N,) float64 window size
    m_p; weight: (N,) screen_weight or None (no LOD).
    """

    order: np.ndarray
    group: np.ndarray
    normals: np.ndarray
    origins: np.ndarray
    cls: np.ndarray
    start: np.ndarray
    neighbours: np.ndarray
    weight: np.ndarray | None


def _pixels_in_order(backend, surf, group, group_normals, start, neighbours, weight) -> _Pixels:
    """The pixels of surf (PixelHits) sorted for the cast, with their ray inputs."""
    from skypoint.geometry.morton import morton_order
    from skypoint.light.raycast import offset_origins
    from skypoint.light.sampling import point_hash

    order = morton_order(surf.points)
    order = order[backend.order(surf.points[order])]
    normals = group_normals[group[order]].astype(np.float32)
    cls = (point_hash(surf.points, backend.corner)[order] % np.uint32(backend.strata)).astype(np.int64)
    return _Pixels(order, group[order], normals, offset_origins(surf.points[order], normals), cls, start[order],
                   neighbours[order], None if weight is None else weight[order])


@dataclass(frozen=True)
class _Sums:
    """Per pixel in cast order, (N, 3) float64 RGB lux: the visible kept
    elements, the visible and all residual samples, the unshadowed dropped
    and unshadowed total light; used (N,) int32 j_p; rays: sky rays cast."""

    kept: np.ndarray
    sampled: np.ndarray
    cast: np.ndarray
    dropped: np.ndarray
    total: np.ndarray
    used: np.ndarray
    rays: int


def _cast_chunk(backend, pixels: _Pixels, group_normals, span: slice, mu: float, min_elements: int,
                buffered: bool, sums: _Sums) -> int:
    """Plan and cast the pixels span of pixels, adding to sums; returns the rays cast."""
    colour = backend.colour.astype(np.float64)
    groups, group = np.unique(pixels.group[span], return_inverse=True)
    group = group.ravel().astype(np.int64)
    energy = np.maximum(group_normals[groups] @ backend.vectors.T, 0.0).astype(np.float32)    # (G, n) E_i
    weight = None if pixels.weight is None else pixels.weight[span]
    threshold, sums.used[span] = plan_groups(energy, group, weight, mu, min_elements)
    spacing = (threshold * pixels.neighbours[span]).astype(np.float32)
    tables = group_tables(energy, group, sums.used[span], colour)
    sums.total[span] = tables.unshadowed_rgb[group]
    kept = sums.used[span].astype(np.int64)
    dropped_rgb(tables, group, kept, colour, sums.dropped[span])
    plan = PixelPlan(group, kept, tables.rank, tables.plan_of, energy, tables.cumulative, spacing, pixels.start[span])
    geometry = ray_geometry(pixels.origins[span], pixels.normals[span], backend.strata_dirs[0], pixels.cls[span],
                            backend.straddle, backend.representative)
    out = PixelSums(sums.kept[span], sums.sampled[span], sums.cast[span])
    if buffered:
        return cast_buffered(backend.rays, plan, geometry, colour, out)
    return cast_packets(backend.rays.packets, plan, geometry, colour, out)


def _cast(backend, pixels: _Pixels, group_normals, mu: float, min_elements: int, buffered: bool) -> _Sums:
    """Every chunk of CHUNK_PIXELS pixels planned and cast (sums in cast order)."""
    n = len(pixels.order)
    sums = _Sums(*(np.zeros((n, 3)) for _ in range(5)), np.zeros(n, np.int32), 0)
    rays = 0
    for first in range(0, n, CHUNK_PIXELS):
        rays += _cast_chunk(backend, pixels, group_normals, slice(first, first + CHUNK_PIXELS), mu, min_elements,
                            buffered, sums)
    return _Sums(sums.kept, sums.sampled, sums.cast, sums.dropped, sums.total, sums.used, rays)


def _sun_lux(backend, pixels: _Pixels) -> np.ndarray:
    """(N,) float64 direct sun illuminance (lux) at the pixels, in their own order."""
    sun_lux = np.zeros(len(pixels.order))
    sun = backend.sun
    if sun is not None:
        lit = pixels.normals @ sun.direction.astype(np.float32) > 0
        visible = backend.rays.sun(pixels.origins, sun.direction, lit)
        cos = np.maximum(pixels.normals.astype(np.float64) @ sun.direction, 0.0)
        sun_lux[pixels.order] = sun.direct_normal_illuminance * cos * visible
    return sun_lux


def pooled_light(backend, surf, shape, lod: LodInputs | None, mu: float, alpha: float, pool: int,
                 min_elements: int | None = None, buffered: bool | None = None) -> tuple[Illuminance, dict]:
    """Sky and sun light at a still's pixels, the residual pooled over pool x pool pixels.

    backend: a skypoint.light.raycast.RaycastBackend (samples=1); surf: the
    frame's PixelHits; shape (h, w); lod: LodInputs per pixel (None: every
    element, nothing sampled); mu (lux x pixels), alpha (1/Omega_pixel);
    pool: K (odd; 1: each pixel's residual its own); buffered: rays through a
    buffer and the ray engine's occluded (default: unless the engine traces
    packets inside the compiled loop). Returns the Illuminance and {"rays": sky rays cast}.
    """
    from skypoint.light.lod import screen_weight
    from skypoint.light.sampling import point_hash

    if backend.samples != 1:
        raise InputError("--lod-pool needs one visibility sample per element (--samples 1)")
    min_elements = defaults.LOD.min_elements if min_elements is None else int(min_elements)
    buffered = backend.rays.packets is None if buffered is None else buffered
    n = len(surf.points)
    if n == 0:
        return Illuminance(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int32)), {"rays": 0}
    group, group_normals = normal_groups(surf.triangle, surf.normals)
    weight = None if lod is None else screen_weight(lod, alpha)
    jitter = (point_hash(surf.points, backend.corner) >> np.uint32(8)).astype(np.float64) / 2**24
    start = interleaved_start(surf.rows, surf.cols, pool, jitter)
    window, neighbours = None, np.ones(n)
    if lod is not None and pool > 1:
        window = Window(shape, surf.rows, surf.cols, group, group_normals, surf.points, surf.distance, surf.cos,
                        float(np.sqrt(1.0 / alpha)), pool)
        neighbours = window.counts()
    pixels = _pixels_in_order(backend, surf, group, group_normals, start, neighbours, weight)
    sums = _cast(backend, pixels, group_normals, mu, min_elements, buffered)
    back = np.empty(n, np.int64)
    back[pixels.order] = np.arange(n)
    kept, sampled, cast, dropped = sums.kept[back], sums.sampled[back], sums.cast[back], sums.dropped[back]
    if window is not None:
        # where a window cast no residual ray, the kept elements' visible fraction
        residual = window.pool(sampled, cast, dropped, kept, np.maximum(sums.total[back] - dropped, 0.0))
    else:
        residual = sampled
    sky_rgb = kept + residual
    return Illuminance(sky_rgb @ REC709_LUMA, _sun_lux(backend, pixels), sky_rgb, sums.used[back]), {"rays": sums.rays}
