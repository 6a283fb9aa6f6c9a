"""Nearest approach to the camera trajectory (paper §4.2) and the spatial
blocks of the coverage pass: both prune work, so both are checked against
the unpruned computation."""
from __future__ import annotations

import numpy as np

from skypoint.geometry.frustum import block_bounds, blocks_in_view, frustum_planes
from skypoint.geometry.morton import morton_order
from skypoint.preprocess.nearest import PolylineDistance


def _every_segment(points, line):
    """Distance from each point to each segment, the minimum: the definition."""
    a, ab = line[:-1], line[1:] - line[:-1]
    l2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("nsj,sj->ns", points[:, None] - a, ab) / l2, 0, 1)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=2).min(axis=1)


def test_nearest_matches_every_segment(rng):
    # a 300-frame street path with a turn, a stop (zero-length segments) and
    # points from on the path to 500 m off it; groups of 8 so most are pruned
    s = np.linspace(0.0, 1.0, 300)
    line = np.column_stack([np.minimum(s, 0.5) * 600, np.maximum(s - 0.5, 0) * 600, np.full(300, 1.7)])
    line[100:110] = line[100]
    points = line[rng.integers(0, 300, 20000)] + rng.normal(size=(20000, 3)) * [80, 80, 10]
    points[:500] *= 4
    index = PolylineDistance(line, group=8)
    dist, near = index.query(points)
    # float64 on ~1 km coordinates rounds at ~1e-13 m; 1e-9 leaves room
    assert np.abs(dist - _every_segment(points, line)).max() < 1e-9
    assert np.abs(np.linalg.norm(points - near, axis=1) - dist).max() < 1e-9


def test_nearest_single_eye(rng):
    points = rng.normal(size=(100, 3))
    dist, near = PolylineDistance(np.array([[1.0, 2.0, 3.0]])).query(points)
    assert np.allclose(near, [1.0, 2.0, 3.0]) and np.allclose(dist, np.linalg.norm(points - [1, 2, 3], axis=1))


def test_block_cull_keeps_every_point_in_view(rng):
    """A block is dropped only if none of its points passes the shader's own
    test (in front of the near plane, inside the frustum widened by a margin)."""
    points = rng.uniform(-200, 200, size=(50000, 3))
    order = morton_order(points, quantise="scale")
    assert sorted(order) == list(range(len(points)))
    points = points[order]
    first, lo, hi = block_bounds(points, 256)
    eye = np.array([3.0, -20.0, 1.7])
    fwd = np.array([0.3, 1.0, -0.05])
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0, 0, 1])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    half, margin, near = (0.77, 0.58), (1.035, 1.05), 0.3
    kept = np.zeros(len(first), bool)
    kept[blocks_in_view(lo, hi, eye, frustum_planes(eye, right, up, fwd, half, margin, near))] = True
    rel = points - eye
    z = rel @ fwd
    seen = (z > near) & (np.abs(rel @ right) <= margin[0] * half[0] * z) & (np.abs(rel @ up) <= margin[1] * half[1] * z)
    block_of = np.repeat(np.arange(len(first)), np.diff(np.append(first, len(points))))
    assert seen.any() and np.all(kept[block_of[seen]])
    # Morton blocks are compact: most of the cube is culled (~1/6 of it is in view)
    assert kept.mean() < 0.5
