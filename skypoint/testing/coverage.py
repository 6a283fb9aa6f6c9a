"""The coverage rule in numpy: which pixels of frame k the stored points cover.

The twin of shaders/coverage.glsl (read its header for the rule): each point
is a surfel, the ellipse through the corners of the pixel it was acquired
from, on its tangent plane; a pixel is covered when its centre ray meets a
surfel within defaults.ACQUIRE.cover_depth_rel of the mesh depth there. Used by tests as an
independent check of the GPU acquisition, and by anyone who wants to know how
densely a database covers a view. float64 throughout.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.geometry.surfels import surfel_axes


def covered_pixels(path: CameraPath, k: int, mesh_depth: np.ndarray, position: np.ndarray, normal: np.ndarray,
                   footprint: np.ndarray, frame: np.ndarray, max_splat_px: int | None = None,
                   max_elongation: float | None = None) -> np.ndarray:
    """(h, w) bool, top row first: pixels of frame k covered by the points.

    mesh_depth: (h, w) eye depth (m, along the view axis) of the mesh in each
    pixel, inf where there is none. position, normal (N, 3); footprint (N,) m^2;
    frame (N,) the frame that acquired each point; max_splat_px: the largest
    reach (px) of a surfel (defaults.ACQUIRE.cover_max_splat_px when None);
    max_elongation: surfel_axes'.
    """
    cap = defaults.ACQUIRE.cover_max_splat_px if max_splat_px is None else int(max_splat_px)
    w, h = path.resolution
    eye = path.eyes[k]
    right, up, fwd = path.basis(k)
    tan = np.tan(np.radians(path.fov_y) / 2)
    p = np.asarray(position, np.float64)
    n = np.asarray(normal, np.float64)
    to_eye = eye - p
    dist = np.linalg.norm(to_eye, axis=1)
    z = (p - eye) @ fwd
    # in front, facing the eye, and projecting within a splat of the image
    margin = 1.0 + 2.0 * (cap + 1) / min(w, h)
    zs = np.maximum(z, path.near)
    keep = (np.einsum("ij,ij->i", n, to_eye) >= defaults.ACQUIRE.cover_min_facing_cos * dist) & (z > path.near) & \
        (np.abs((p - eye) @ right) <= margin * zs * tan * path.aspect) & (np.abs((p - eye) @ up) <= margin * zs * tan)
    p, n, dist, z = p[keep], n[keep], dist[keep], z[keep]
    u, v, ru, rv = surfel_axes(p, n, np.asarray(footprint)[keep], path.eyes[np.asarray(frame)[keep]],
                               max_elongation)
    pixel_angle = 2 * tan / h
    big_r = np.minimum(1.1 * ru * dist / (z * z * pixel_angle), cap)
    # projected centre in pixels with the origin at the bottom-left, as in GL
    fx = ((p - eye) @ right / (z * tan * path.aspect) * 0.5 + 0.5) * w
    fy = ((p - eye) @ up / (z * tan) * 0.5 + 0.5) * h
    cx, cy = np.floor(fx).astype(int), np.floor(fy).astype(int)
    lo_x, hi_x = np.ceil(fx - big_r - 0.5).astype(int) - cx, np.floor(fx + big_r - 0.5).astype(int) - cx
    lo_y, hi_y = np.ceil(fy - big_r - 0.5).astype(int) - cy, np.floor(fy + big_r - 0.5).astype(int) - cy
    pn = np.einsum("ij,ij->i", n, p - eye)
    covered = np.zeros((h, w), bool)   # GL rows (bottom first) until the end
    depth_gl = mesh_depth[::-1]
    for dy in range(int(lo_y.min(initial=0)), int(hi_y.max(initial=0)) + 1):
        for dx in range(int(lo_x.min(initial=0)), int(hi_x.max(initial=0)) + 1):
            sel = np.nonzero((lo_x <= dx) & (dx <= hi_x) & (lo_y <= dy) & (dy <= hi_y))[0]
            x, y = cx[sel] + dx, cy[sel] + dy
            inside = (x >= 0) & (x < w) & (y >= 0) & (y < h)
            sel, x, y = sel[inside], x[inside], y[inside]
            ndx = (x + 0.5) / w * 2 - 1
            ndy = (y + 0.5) / h * 2 - 1
            d = fwd + (ndx * tan * path.aspect)[:, None] * right + (ndy * tan)[:, None] * up
            dn = np.einsum("ij,ij->i", n[sel], d)
            ok = np.abs(dn) >= 1e-8
            s = np.where(ok, pn[sel] / np.where(ok, dn, 1.0), 0.0)
            off = eye + s[:, None] * d - p[sel]
            cu = np.einsum("ij,ij->i", off, u[sel]) / ru[sel]
            cv = np.einsum("ij,ij->i", off, v[sel]) / rv[sel]
            zm = depth_gl[y, x]
            hit = ok & (s > path.near) & (cu * cu + cv * cv <= 1.0) & np.isfinite(zm) & \
                (np.abs(s - zm) <= defaults.ACQUIRE.cover_depth_rel * zm)
            covered[y[hit], x[hit]] = True
    return covered[::-1]
