"""Spatial blocks of stored points for the coverage pass (paper §4.1).

Most stored points are out of view in any one frame, so the coverage
shader works on blocks:
each frame's new points are put in Morton order and cut into blocks of
BLOCK_POINTS (one compute work group each), and every frame only the blocks
whose bounding box can reach the image are dispatched. The cull is
conservative against the shader's own per-point test (the frustum widened by
a splat), so the covered pixels are exactly those of testing every point.
No GL here.
"""
from __future__ import annotations

import numpy as np

#: Points per block = invocations per work group of shaders/coverage.glsl.
BLOCK_POINTS = 256

#: Bits per axis of the Morton key: 2^10 cells across a frame's points.
_MORTON_BITS = 10


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """(N,) uint64 < 2^10 -> the bits moved to every third position."""
    v = v & 0x3FF
    v = (v | (v << 16)) & 0x030000FF
    v = (v | (v << 8)) & 0x0300F00F
    v = (v | (v << 4)) & 0x030C30C3
    return (v | (v << 2)) & 0x09249249


def morton_order(position: np.ndarray) -> np.ndarray:
    """(N,) int64 permutation putting points (N, 3) m in Z-order over their own
    bounding box, so consecutive points are near each other (stable on ties)."""
    p = np.asarray(position, np.float64)
    if p.shape[0] == 0:
        return np.zeros(0, np.int64)
    lo, hi = p.min(axis=0), p.max(axis=0)
    scale = ((1 << _MORTON_BITS) - 1) / np.maximum(hi - lo, 1e-9)
    q = ((p - lo) * scale).astype(np.uint64)
    key = _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << 1) | (_spread_bits(q[:, 2]) << 2)
    return np.argsort(key, kind="stable")


def block_bounds(position: np.ndarray, block: int = BLOCK_POINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(first (B,) int64 index, lo (B, 3), hi (B, 3) float64 m) of consecutive
    blocks of `block` points (the last may be short) of position (N, 3)."""
    p = np.asarray(position, np.float64)
    first = np.arange(0, p.shape[0], block, dtype=np.int64)
    if first.size == 0:
        return first, np.zeros((0, 3)), np.zeros((0, 3))
    return first, np.minimum.reduceat(p, first, axis=0), np.maximum.reduceat(p, first, axis=0)


def frustum_planes(eye: np.ndarray, right: np.ndarray, up: np.ndarray, forward: np.ndarray,
                   half_extent: tuple[float, float], margin: tuple[float, float],
                   near: float) -> tuple[np.ndarray, np.ndarray]:
    """(normals (5, 3), offsets (5,)) of the half-spaces g(p) = n.(p - eye) + c
    <= 0 whose intersection is the region the coverage shader keeps: in front
    of the near plane and |x_ndc| <= margin_x, |y_ndc| <= margin_y.
    half_extent: (tan(fov_y/2) * aspect, tan(fov_y/2)); margin: NDC bounds."""
    r, u, f = (np.asarray(a, np.float64) for a in (right, up, forward))
    sx, sy = margin[0] * half_extent[0], margin[1] * half_extent[1]
    normals = np.array([r - sx * f, -r - sx * f, u - sy * f, -u - sy * f, -f])
    return normals, np.array([0.0, 0.0, 0.0, 0.0, near])


def blocks_in_view(lo: np.ndarray, hi: np.ndarray, eye: np.ndarray, planes: tuple[np.ndarray, np.ndarray],
                   slack: float = 1e-5) -> np.ndarray:
    """(K,) int64 indices of the boxes [lo, hi] (B, 3) not wholly outside one
    of the half-spaces `planes` (frustum_planes). A box is dropped only when
    its nearest corner misses a plane by more than `slack` relative to its
    distance (float32 rounding in the shader is ~1e-7 of that)."""
    normals, offsets = planes
    c = (np.asarray(lo, np.float64) + np.asarray(hi, np.float64)) / 2 - eye
    e = (np.asarray(hi, np.float64) - np.asarray(lo, np.float64)) / 2
    # min over the box of g = n.(centre - eye) - |n|.extent + offset
    g = c @ normals.T - e @ np.abs(normals).T + offsets
    scale = (np.linalg.norm(c, axis=1) + np.linalg.norm(e, axis=1) + 1.0)[:, None] * \
        np.linalg.norm(normals, axis=1)[None, :]
    return np.nonzero(~np.any(g > slack * scale, axis=1))[0]
