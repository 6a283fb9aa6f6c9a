"""One camera the point renderer draws from: a frame of the path, or the free
camera of `play`. Also the CPU side of a frame's point selection (no GL here):
the frustum test of chunk bounds, and the point LOD that draws only a prefix
of a far chunk (points_cloud stores each chunk's points in an order whose
every prefix is an even subset), because points denser than pixels add
nothing to the image but time."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from skypoint.camera_path import CameraPath, camera_basis, look_at, perspective
from skypoint.jit import numba


@dataclass(frozen=True)
class View:
    """eye, target: (3,) float64 metres; fov_y degrees (vertical); near/far m;
    resolution (w, h) px. Up is +z as everywhere in skypoint."""

    eye: np.ndarray
    target: np.ndarray
    fov_y: float
    near: float
    far: float
    resolution: tuple[int, int]

    @classmethod
    def from_path(cls, path: CameraPath, k: int) -> "View":
        return cls(np.asarray(path.eyes[k], np.float64), np.asarray(path.targets[k], np.float64),
                   path.fov_y, path.near, path.far, tuple(path.resolution))

    @property
    def aspect(self) -> float:
        return self.resolution[0] / self.resolution[1]

    def view_matrix(self) -> np.ndarray:
        """(4, 4) float64 world -> camera."""
        return look_at(self.eye, self.target)

    def view_projection(self) -> np.ndarray:
        """(4, 4) float64 world -> clip (OpenGL); read-only (computed once: a
        frame asks for it several times, and numpy's small-array calls add
        up to a millisecond a frame)."""
        return self._view_projection

    @cached_property
    def _view_projection(self) -> np.ndarray:
        vp = perspective(self.fov_y, self.aspect, self.near, self.far) @ self.view_matrix()
        vp.flags.writeable = False
        return vp

    def focal_px(self) -> float:
        """Pixels per unit of tan(angle) vertically: h / (2 tan(fov_y / 2))."""
        return self.resolution[1] / (2.0 * np.tan(np.radians(self.fov_y) / 2.0))

    def ray_basis(self) -> np.ndarray:
        """(3, 3) float64 rows right*tan*aspect, up*tan, forward: the direction
        through NDC (x, y) is x*row0 + y*row1 + row2 (CameraPath.pixel_directions);
        read-only, computed once."""
        return self._ray_basis

    @cached_property
    def _ray_basis(self) -> np.ndarray:
        r, u, f = camera_basis(self.eye, self.target)
        t = np.tan(np.radians(self.fov_y) / 2.0)
        basis = np.stack([r * t * self.aspect, u * t, f])
        basis.flags.writeable = False
        return basis


def _cull(bounds: np.ndarray, view_projection: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(indices (m,) int64 of the chunks not wholly outside one clip plane,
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
    """_cull's loop: fills keep[:m], depth[:m] and returns m."""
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
    return _cull(bounds, view_projection)[0]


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
    The bound: docs/lod.md#point-lod."""
    vis, depth = _cull(bounds, view.view_projection())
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
