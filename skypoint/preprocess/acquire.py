"""Point acquisition (paper §4.1): the GL ID buffer's pixels of frame k
(skypoint.gl.id_buffer) turned into surface points by intersecting each
pixel's view ray with its triangle exactly (skypoint.geometry.intersect),
with their LOD inputs (nearest approach to the path, view cosine, footprint).
"""
from __future__ import annotations

import numpy as np

from skypoint.camera.path import CameraPath
from skypoint.db.codec import decode_octahedral, encode_octahedral
from skypoint.geometry.intersect import footprint, pixel_hits, pixel_solid_angle
from skypoint.gl.id_buffer import IdBuffer
from skypoint.preprocess.nearest import PolylineDistance, view_cosine
from skypoint.scene import Scene


class Acquirer(IdBuffer):
    """The ID buffer and coverage state of one scene and camera path, and the
    new points of each frame (acquire)."""

    def __init__(self, scene: Scene, path: CameraPath, ctx=None, max_splat_px: int | None = None,
                 max_elongation: float | None = None):
        """As IdBuffer's (max_splat_px, max_elongation: the surfels' reach and cap)."""
        self._normals = scene.face_normals
        self._corners = scene.vertices[scene.triangles]          # (T, 3, 3) float64, once
        self._trajectory = PolylineDistance(path.polyline)
        super().__init__(scene, path, ctx, max_splat_px, max_elongation)

    def acquire(self, k: int) -> dict[str, np.ndarray]:
        """The new points of frame k in their stored encoding (schema.POINT_COLUMNS),
        in pixel order (top row first); does not add them to the coverage state.
        Adds the seconds of its stages to `timings` (a finish() after the ID
        draw so the coverage time is its own; read-back counts as coverage)."""
        import time

        t0 = time.perf_counter()
        self.draw_ids(k)
        self.ctx.finish()
        t1 = time.perf_counter()
        ids = self.finish_ids(k, cover=True)
        t2 = time.perf_counter()
        cols = points_from_ids(self.scene, self.path, k, ids, self._normals, self._trajectory, self._corners)
        t3 = time.perf_counter()
        for name, dt in (("id_draw", t1 - t0), ("coverage", t2 - t1), ("numpy", t3 - t2)):
            self.timings[name] += dt
        return cols


def points_from_ids(scene: Scene, path: CameraPath, k: int, ids: np.ndarray,
                    face_normals: np.ndarray | None = None, trajectory: PolylineDistance | None = None,
                    corners: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Stored columns of the points behind the non-zero pixels of `ids` (h, w).
    face_normals (T, 3), trajectory (the path's polyline index) and corners
    (T, 3, 3): the scene's and path's, passed in when already built."""
    h = pixel_hits(scene, path, k, ids, face_normals, corners)
    tri, position = h.triangle, h.points.astype(np.float32)
    normal_oct = encode_octahedral(h.normals)
    # LOD inputs from the stored (rounded) values, so a resumed run matches.
    dist, near = (trajectory or PolylineDistance(path.polyline)).query(position)
    cos_view = view_cosine(position, decode_octahedral(normal_oct), near)
    fp = footprint(h.distance, pixel_solid_angle(path, k, h.directions), h.cos)
    return {"position": position, "normal_oct": normal_oct, "albedo": scene.albedo[tri].astype(np.float32),
            "triangle": tri.astype(np.int32), "footprint": fp.astype(np.float32),
            "nearest_distance": dist.astype(np.float32), "cos_view": cos_view.astype(np.float16)}
