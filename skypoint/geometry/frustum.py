"""Frustum culling of boxes, the one home of both tests: the coverage pass's
camera-basis planes (blocks of stored points, below) and the point
renderer's clip-space planes (cull_boxes, visible_chunks).

Spatial blocks of stored points for the coverage pass (paper §4.1).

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

from skypoint.jit import numba

#: Points per block = invocations per work group of shaders/coverage.glsl.
BLOCK_POINTS = 256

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


def cull_boxes(bounds: np.ndarray, view_projection: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(indices (m,) int64 of the boxes (c, 2, 3) not wholly outside one clip plane,
    their boxes' nearest view depth (m,) m: the least clip w over the box).
    A box is outside plane a.p + b >= 0 when the plane's largest value over
    it, a.centre + |a|.half + b, is negative: the same as all 8 corners
    outside, without building them. In one compiled loop (cheaper than
    numpy's calls per frame)."""
    b = np.ascontiguousarray(bounds, np.float64).reshape(-1, 2, 3)
    vp = np.asarray(view_projection, np.float64)
    w = vp[3]
    planes = np.ascontiguousarray(np.stack([w - vp[0], w + vp[0], w - vp[1], w + vp[1], w - vp[2], w + vp[2]]))
    keep = np.empty(b.shape[0], np.int64)
    depth = np.empty(b.shape[0])
    m = _cull_loop(b, planes, np.ascontiguousarray(w), keep, depth)
    return keep[:m], depth[:m]


@numba.njit(cache=True)
def _cull_loop(bounds, planes, w, keep, depth):
    """cull_boxes' loop: fills keep[:m], depth[:m] and returns m."""
    m = 0
    for c in range(bounds.shape[0]):
        cx, cy, cz = (0.5 * (bounds[c, 1, 0] + bounds[c, 0, 0]), 0.5 * (bounds[c, 1, 1] + bounds[c, 0, 1]),
                      0.5 * (bounds[c, 1, 2] + bounds[c, 0, 2]))
        hx, hy, hz = (0.5 * (bounds[c, 1, 0] - bounds[c, 0, 0]), 0.5 * (bounds[c, 1, 1] - bounds[c, 0, 1]),
                      0.5 * (bounds[c, 1, 2] - bounds[c, 0, 2]))
        inside = True
        for k in range(6):
            top = (cx * planes[k, 0] + cy * planes[k, 1] + cz * planes[k, 2] + hx * abs(planes[k, 0])
                   + hy * abs(planes[k, 1]) + hz * abs(planes[k, 2]) + planes[k, 3])
            if top < 0.0:
                inside = False
                break
        if inside:
            keep[m] = c
            depth[m] = cx * w[0] + cy * w[1] + cz * w[2] - (hx * abs(w[0]) + hy * abs(w[1]) + hz * abs(w[2])) + w[3]
            m += 1
    return m


def visible_chunks(bounds: np.ndarray, view_projection: np.ndarray) -> np.ndarray:
    """Indices (m,) int64 of chunks whose box (c, 2, 3) is not wholly outside
    one clip plane of view_projection (4, 4): conservative frustum culling."""
    return cull_boxes(bounds, view_projection)[0]
