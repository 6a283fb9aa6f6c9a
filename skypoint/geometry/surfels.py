"""Surfels: the ellipse a stored point stands for, through the corners of the
pixel it was acquired from, on its tangent plane (the rule of
shaders/coverage.glsl, the acquisition's coverage and the point renderer's
splats). float64 numpy, no GL.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults


def surfel_axes(position: np.ndarray, normal: np.ndarray, footprint: np.ndarray, acquired_from: np.ndarray,
                max_elongation: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(u (N,3), v (N,3), ru (N,), rv (N,)): the surfel ellipse's unit axes and
    semi-axes (m) from the footprint and the eye (N, 3) that acquired each
    point; ru <= max_elongation * rv (defaults.ACQUIRE.surfel_max_elongation when None)."""
    k = defaults.ACQUIRE.surfel_max_elongation if max_elongation is None else float(max_elongation)
    p, n = np.asarray(position, np.float64), np.asarray(normal, np.float64)
    ray0 = p - acquired_from
    ray0 /= np.linalg.norm(ray0, axis=1, keepdims=True)
    dn = np.einsum("ij,ij->i", ray0, n)
    cos0 = np.maximum(np.abs(dn), defaults.ACQUIRE.footprint_min_cos)
    a = np.sqrt(np.asarray(footprint, np.float64) * cos0)
    u = ray0 - dn[:, None] * n
    ulen = np.linalg.norm(u, axis=1)
    alt = np.where((np.abs(n[:, 2]) < 0.9)[:, None], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    u = np.where((ulen ** 2 > 1e-12)[:, None], u / np.maximum(ulen, 1e-300)[:, None], np.cross(n, alt))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u), np.sqrt(0.5) * a * np.minimum(1.0 / cos0, k), np.sqrt(0.5) * a
