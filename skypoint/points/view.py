"""The CPU side of a frame's point selection (no GL here): the frustum test
of chunk bounds (skypoint.geometry.frustum), and the point LOD that draws only a prefix
of a far chunk (points.cloud stores each chunk's points in an order whose
every prefix is an even subset), because points denser than pixels add
nothing to the image but time."""
from __future__ import annotations

import numpy as np

from skypoint.camera.view import View
from skypoint.geometry.frustum import cull_boxes
from skypoint.jit import numba


def lod_chunks(bounds: np.ndarray, counts: np.ndarray, area: np.ndarray, axis_area: np.ndarray, view: View,
               points_per_pixel: float | None, least: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """The frame's point selection: (visible chunk indices (m,) int64, points
    to draw of each (m,) int64, a prefix of the chunk).

    bounds (c, 2, 3) chunk boxes, counts (c,) their points, area (c,) m^2 the
    surface they stand for and axis_area (c, 3) its projections along x, y,
    z (PointCloud.chunk_area: estimates from above). A chunk whose surface
    can cover at most P pixels draws min(count, max(ceil(points_per_pixel *
    P), least)) points (fewer than a block of the renderer's saves next to
    nothing); None draws every point of the visible chunks.

    P bounds the projection from above (the box's nearest depth, its largest
    angle off the view axis), so the density drawn on screen is at least
    points_per_pixel; a box reaching the near plane draws everything.
    The bound: docs/playback.md#lod."""
    vis, depth = cull_boxes(bounds, view.view_projection())
    n = np.asarray(counts, np.int64)[vis]
    if points_per_pixel is None or not len(vis):
        return vis, n
    t = np.tan(np.radians(view.fov_y) / 2.0)
    corner = float(np.arctan(t * np.sqrt(1.0 + view.aspect**2)))
    drawn = np.empty(len(vis), np.int64)
    _lod_loop(np.ascontiguousarray(bounds, np.float64).reshape(-1, 2, 3), np.asarray(area, np.float64),
              np.ascontiguousarray(axis_area, np.float64), vis, depth, n, np.asarray(view.eye, np.float64),
              np.ascontiguousarray(view.ray_basis()[2]), float(view.focal_px()), float(view.near), corner,
              float(points_per_pixel), float(least), drawn)
    return vis, drawn


@numba.njit(cache=True)
def _lod_loop(bounds, area, axis_area, vis, depth, n, eye, fwd, focal, near, corner, points_per_pixel, least,
              drawn):
    """lod_chunks' rule per visible chunk vis[j] (nearest view depth
    depth[j], n[j] points) into drawn[j], in one compiled loop (cheaper
    than numpy's calls per frame)."""
    for j in range(len(vis)):
        c = vis[j]
        if depth[j] <= near:
            drawn[j] = n[j]
            continue
        tx = 0.5 * (bounds[c, 0, 0] + bounds[c, 1, 0]) - eye[0]
        ty = 0.5 * (bounds[c, 0, 1] + bounds[c, 1, 1]) - eye[1]
        tz = 0.5 * (bounds[c, 0, 2] + bounds[c, 1, 2]) - eye[2]
        dist = max(np.sqrt(tx * tx + ty * ty + tz * tz), 1e-9)
        sx, sy, sz = bounds[c, 1, 0] - bounds[c, 0, 0], bounds[c, 1, 1] - bounds[c, 0, 1], bounds[c, 1, 2] - bounds[c, 0, 2]
        spread = np.arcsin(min(0.5 * np.sqrt(sx * sx + sy * sy + sz * sz) / dist, 1.0))
        a = area[c]
        seen = min(axis_area[c, 0] * abs(tx / dist) + axis_area[c, 1] * abs(ty / dist)
                   + axis_area[c, 2] * abs(tz / dist) + a * spread, a)
        # 1 / cos of the largest angle off the view axis in the box (<= the image corner's)
        off = np.arccos(min(max((tx * fwd[0] + ty * fwd[1] + tz * fwd[2]) / dist, -1.0), 1.0)) + spread
        pixels = seen * (focal / max(depth[j], near)) ** 2 / np.cos(min(off, corner))
        drawn[j] = min(n[j], int(max(np.ceil(points_per_pixel * pixels), least)))
