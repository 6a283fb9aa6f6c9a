"""Points as the renderer wants them: plain arrays, sorted for cache locality
and cut into chunks with bounds for CPU frustum culling (no GL here).

The renderer takes a PointCloud, not the database, so it can be tested on
synthetic points and fed from any source.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.defaults import POINT_CHUNK

#: Database fields a PointCloud is read from.
CLOUD_FIELDS = ("position", "normal", "rgb", "footprint", "lux", "frame")


@dataclass(frozen=True)
class PointCloud:
    """Coloured surface points.

    position: (n, 3) float32 metres. rgb: (n, 3) float32 linear pixel value,
    cd/m^2. footprint: (n,) float32 m^2, the surface area a point stands for.
    lux: (n,) float32 illuminance (sky + sun), or None.
    normal: (n, 3) float32 unit normals, or None (splats then face the viewer).
    axis_u: (n, 3) float32 unit major axis of each point's surfel, radii:
    (n, 2) float32 its semi-axes (m): the ellipse through the corners of the
    pixel that acquired it, on its tangent plane (skypoint.db.coverage, the
    rule the database's acquisition used); None without normals.
    chunk_start: (c + 1,) int64 offsets of the culling chunks (consecutive runs).
    chunk_bounds: (c, 2, 3) float32 [min, max] corner of each chunk.
    """

    position: np.ndarray
    rgb: np.ndarray
    footprint: np.ndarray
    lux: np.ndarray | None
    chunk_start: np.ndarray
    chunk_bounds: np.ndarray
    normal: np.ndarray | None = None
    axis_u: np.ndarray | None = None
    radii: np.ndarray | None = None

    @property
    def n_points(self) -> int:
        return int(self.position.shape[0])

    @property
    def n_chunks(self) -> int:
        return int(self.chunk_bounds.shape[0])


def morton_order(position: np.ndarray, bits: int = 10) -> np.ndarray:
    """(n,) int64 permutation sorting points along a 3-D Morton (Z-order) curve,
    so neighbours in memory are neighbours in space and on screen."""
    p = np.asarray(position, np.float64)
    if p.shape[0] == 0:
        return np.zeros(0, np.int64)
    lo, hi = p.min(axis=0), p.max(axis=0)
    q = ((p - lo) / np.maximum(hi - lo, 1e-9) * ((1 << bits) - 1)).astype(np.uint64)
    code = np.zeros(p.shape[0], np.uint64)
    for b in range(bits):
        for axis in range(3):
            code |= ((q[:, axis] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + axis)
    return np.argsort(code, kind="stable")


def make_cloud(position: np.ndarray, rgb: np.ndarray, footprint: np.ndarray, lux: np.ndarray | None = None,
               normal: np.ndarray | None = None, acquired_from: np.ndarray | None = None,
               chunk: int = POINT_CHUNK) -> PointCloud:
    """Sort points in Morton order and chunk them. Arrays as in PointCloud
    (any float dtype; copied to float32). acquired_from: (n, 3) eye of the
    frame that acquired each point (shapes its surfel); None: a facing disc."""
    position = np.asarray(position, np.float32).reshape(-1, 3)
    n = position.shape[0]
    rgb = np.asarray(rgb, np.float32).reshape(n, 3)
    footprint = np.asarray(footprint, np.float32).reshape(n)
    order = morton_order(position)
    position, rgb, footprint = position[order], rgb[order], footprint[order]
    if lux is not None:
        lux = np.asarray(lux, np.float32).reshape(n)[order]
    axis_u = radii = None
    if normal is not None:
        from skypoint.db.coverage import surfel_axes

        normal = np.asarray(normal, np.float32).reshape(n, 3)[order]
        eye = (position.astype(np.float64) + normal if acquired_from is None
               else np.asarray(acquired_from, np.float64).reshape(n, 3)[order])
        u, _, ru, rv = surfel_axes(position, normal, footprint, eye)
        axis_u, radii = u.astype(np.float32), np.stack([ru, rv], axis=1).astype(np.float32)
    starts = np.arange(0, n, chunk, dtype=np.int64)
    chunk_start = np.append(starts, n).astype(np.int64)
    if n:
        lo = np.minimum.reduceat(position, starts, axis=0)
        hi = np.maximum.reduceat(position, starts, axis=0)
        bounds = np.stack([lo, hi], axis=1).astype(np.float32)
    else:
        bounds = np.zeros((0, 2, 3), np.float32)
    return PointCloud(position, rgb, footprint, lux, chunk_start, bounds, normal, axis_u, radii)


def cloud_from_database(db, colouring: str | None = None, frames=None) -> PointCloud:
    """Read every committed point of an open skypoint database into a PointCloud.
    Raises DatabaseError (from the reader) when it has no colours."""
    data = db.read(list(CLOUD_FIELDS), colouring=colouring, frames=frames)
    eyes = db.camera_path().eyes[np.asarray(data["frame"], np.int64)]
    return make_cloud(data["position"], data["rgb"], data["footprint"], data["lux"], data["normal"], eyes)
