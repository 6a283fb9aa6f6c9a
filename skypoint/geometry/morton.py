"""Morton (Z-order) permutation of 3-D points, the one home of the curve: 10
bits per axis over the points' own bounding box, bit b of axis a at 3b + a
(x lowest), argsort stable on ties, so neighbours in memory are neighbours in
space. Three callers quantise a coordinate to its cell in three ways, kept
apart because a different rounding at a cell edge gives a different order
(other stored points, frames, light): see morton_order's `quantise`.
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba

#: Bits per axis of the Morton key: 2^10 cells across the points' bounding box.
MORTON_BITS = 10
#: The ways morton_order may quantise a coordinate (its `quantise`).
QUANTISE = ("divide", "scale", "native")


def spread_bits(v: np.ndarray) -> np.ndarray:
    """(N,) unsigned < 2^10 -> the bits moved to every third position (same dtype)."""
    t = v.dtype.type
    v = v & t(0x3FF)
    v = (v | (v << t(16))) & t(0x030000FF)
    v = (v | (v << t(8))) & t(0x0300F00F)
    v = (v | (v << t(4))) & t(0x030C30C3)
    return (v | (v << t(2))) & t(0x09249249)


@numba.njit(parallel=True, cache=True)
def _morton_codes(points, lo, scale, steps):
    """30-bit Z-order codes of points quantised to 1024 steps per axis (lo,
    scale (3,); steps 1023 in the points' float type, as numpy would round)."""
    n = len(points)
    code = np.zeros(n, np.uint64)
    for i in numba.prange(n):
        c = np.uint64(0)
        for axis in range(3):
            q = np.uint64((points[i, axis] - lo[axis]) / scale[axis] * steps)
            for bit in range(10):
                c |= ((q >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
        code[i] = c
    return code


def morton_order(position: np.ndarray, quantise: str = "native") -> np.ndarray:
    """(N,) int64 permutation putting points (N, 3) m in Z-order over their own
    bounding box (stable on ties). quantise, the cell of coordinate p (lo, span:
    the box's corner and extent, at least 1e-9): "native" (p - lo) / span *
    1023 in the points' own float type, compiled (the light engine's; integers
    as float64), "divide" the same in float64 (the point cloud's; equal to
    native for float64 points), "scale" (p - lo) * (1023 / span) in float64
    (the coverage blocks')."""
    if quantise not in QUANTISE:
        raise ValueError(f"quantise must be one of {', '.join(QUANTISE)}, got {quantise!r}")
    if quantise == "native":
        p = np.ascontiguousarray(position)
        if not np.issubdtype(p.dtype, np.floating):
            p = p.astype(np.float64)
        if len(p) == 0:
            return np.zeros(0, np.int64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        return np.argsort(_morton_codes(p, lo, np.maximum(hi - lo, 1e-9), p.dtype.type((1 << MORTON_BITS) - 1)),
                          kind="stable")
    p = np.asarray(position)
    if p.shape[0] == 0:
        return np.zeros(0, np.int64)
    lo, hi = p.min(axis=0).astype(np.float64), p.max(axis=0).astype(np.float64)
    span = np.maximum(hi - lo, 1e-9)
    steps = (1 << MORTON_BITS) - 1
    # one axis at a time in 32-bit codes (a few bytes a point beside the result)
    code = np.zeros(p.shape[0], np.uint32)
    for axis in range(3):
        if quantise == "scale":
            q = ((p[:, axis].astype(np.float64) - lo[axis]) * (steps / span[axis])).astype(np.uint32)
        else:
            q = ((p[:, axis].astype(np.float64) - lo[axis]) / span[axis] * steps).astype(np.uint32)
        code |= spread_bits(q) << np.uint32(axis)
    return np.argsort(code, kind="stable")
