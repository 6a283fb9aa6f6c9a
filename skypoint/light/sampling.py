"""Directions inside sky elements and per-point hashes (paper §3.1: visibility
sampled over each element's area, not only at its representative direction).

Each element gets a table of defaults.RAYCAST.element_strata directions, one per cell of a
4 x 4 stratified grid in (cos Z, azimuth), uniform in solid angle. A
(point, element) pair picks one entry by a hash of the point's position, so
neighbouring points see different strata and an area average emerges without
casting 16 rays per pair; the hash of position (not of index) makes a point's
result independent of how the points were chunked or ordered.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.sky.types import SkyElements


def strata_directions(elements: SkyElements, strata: int = defaults.RAYCAST.element_strata,
                      seed: int = 0) -> np.ndarray:
    """(n, strata, 3) float32 unit directions, one jittered sample per stratum."""
    side = int(round(np.sqrt(strata)))
    if side * side != strata:
        raise ValueError(f"strata must be a square number, got {strata}")
    rng = np.random.default_rng(seed)
    g = (np.arange(strata) % side, np.arange(strata) // side)
    u = (g[0][:, None] + rng.uniform(0.0, 1.0, (strata, len(elements)))) / side
    v = (g[1][:, None] + rng.uniform(0.0, 1.0, (strata, len(elements)))) / side
    d = elements.sample_directions(u, v)            # (strata, n, 3)
    return np.ascontiguousarray(np.transpose(d, (1, 0, 2)), dtype=np.float32)


#: point_hash's grid (steps per metre): 1 mm, coarser than the float32 rounding of
#: a far-off model's local coordinates (so a moved model keeps its patterns),
#: finer than any two points a frame acquires.
HASH_STEPS_PER_M = 1e3


def point_hash(points: np.ndarray, corner=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(N,) uint32 hash of point positions (N, 3) at 1 mm resolution, taken
    from `corner` (the scene's lowest bounding-box corner: model_corner), so a
    point's sampling pattern is its place on the model's, wherever the model
    lies and whatever origin its scene was given."""
    q = np.round((np.asarray(points, np.float64) - np.asarray(corner, np.float64)) * HASH_STEPS_PER_M)
    q = q.astype(np.int64).astype(np.uint64)
    h = q[:, 0] * np.uint64(73856093) ^ q[:, 1] * np.uint64(19349663) ^ q[:, 2] * np.uint64(83492791)
    h ^= h >> np.uint64(29)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(32)
    return (h & np.uint64(0xFFFFFFFF)).astype(np.uint32)


def model_corner(scene) -> tuple[float, float, float]:
    """The lowest corner (local coordinates) of a scene's bounding box: point_hash's zero."""
    return tuple(float(v) for v in scene.bounds[0])


def element_offsets(n: int, strata: int, seed: int = 1) -> np.ndarray:
    """(n,) int64 random stratum rotation per element: the stratum of a
    (point, element) pair is (point_hash + offset[element]) mod strata, so
    neither neighbouring points nor neighbouring elements repeat a pattern;
    the `samples` strata of one pair then step by an odd stride (distinct,
    and all of them when samples == strata)."""
    return np.random.default_rng(seed).integers(0, strata, n).astype(np.int64)


def class_directions(table: np.ndarray, offsets: np.ndarray, samples: int) -> np.ndarray:
    """(samples, n, S, 3) float32: direction of sample k of element i for points of
    class c = point_hash mod S, the stratum (c + offsets[i] + k * step) mod S."""
    n, strata, _ = table.shape
    step = 1 if samples >= strata else strata // samples + 1
    c = np.arange(strata)
    out = np.empty((samples, n, strata, 3), np.float32)
    for k in range(samples):
        st = (c[None, :] + offsets[:, None] + k * step) % strata
        out[k] = table[np.arange(n)[:, None], st]
    return out
