"""Nearest approach of every point to the camera trajectory (paper §4.2): the
LOD of a point is decided where the camera comes closest to it, where it needs
the most accuracy. The trajectory is the polyline through the frames' eyes, so
points between two frame samples are measured to the segment, not the samples."""
from __future__ import annotations

import numpy as np

from skypoint.defaults import NEAREST_BLOCK_PAIRS


def nearest_on_polyline(points: np.ndarray, polyline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) float64 m from each point (N, 3) to the polyline (F, 3),
    and the nearest polyline point (N, 3) float64. Blocked so memory stays at
    about NEAREST_BLOCK_PAIRS point-segment pairs."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    line = np.asarray(polyline, np.float64).reshape(-1, 3)
    if line.shape[0] == 1:
        line = np.concatenate([line, line])
    centre = line.mean(axis=0)          # work near the origin: less cancellation
    a, b = line[:-1] - centre, line[1:] - centre
    ab = b - a
    l2 = np.einsum("ij,ij->i", ab, ab)
    inv_l2 = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
    a_ab = np.einsum("ij,ij->i", a, ab)
    a2 = np.einsum("ij,ij->i", a, a)
    dist = np.empty(p.shape[0])
    nearest = np.empty_like(p)
    block = max(1, NEAREST_BLOCK_PAIRS // a.shape[0])
    for s in range(0, p.shape[0], block):
        q = p[s:s + block] - centre
        q2 = np.einsum("ij,ij->i", q, q)[:, None]
        q_ab = q @ ab.T - a_ab                                  # (q - a) . ab
        t = np.clip(q_ab * inv_l2, 0.0, 1.0)
        # |q - a - t ab|^2 = |q|^2 - 2 q.a + |a|^2 - 2 t (q - a).ab + t^2 |ab|^2
        d2 = q2 - 2 * (q @ a.T) + a2 - 2 * t * q_ab + t * t * l2
        j = np.argmin(d2, axis=1)
        rows = np.arange(q.shape[0])
        near = a[j] + t[rows, j][:, None] * ab[j]
        nearest[s:s + block] = near + centre
        dist[s:s + block] = np.linalg.norm(q - near, axis=1)    # direct, no cancellation
    return dist, nearest


def view_cosine(points: np.ndarray, normals: np.ndarray, eyes: np.ndarray) -> np.ndarray:
    """(N,) |cos| between each normal and the direction from the point to its eye."""
    d = np.asarray(eyes, np.float64) - np.asarray(points, np.float64)
    n = np.linalg.norm(d, axis=1)
    c = np.einsum("ij,ij->i", d, np.asarray(normals, np.float64)) / np.where(n > 0, n, 1.0)
    return np.where(n > 0, np.abs(c), 1.0)
