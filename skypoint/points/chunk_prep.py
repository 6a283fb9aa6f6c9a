"""One database chunk made ready to draw (no GL here): its points read,
put in Morton and LOD order, given surfels and packed as the renderers
want them (points.cloud.make_cloud, points.pack.pack_points), cut into
pages of CHUNK_POINTS, the renderer's culling chunks. The streamer keeps a
prefix of each page resident; the whole-database cloud is made the same way
(points.cloud.cloud_from_database), so the two draw the same frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.points.cloud import CHUNK_POINTS, chunk_cloud
from skypoint.points.pack import pack_points


def page_counts(n: int) -> np.ndarray:
    """(P,) int64 points of each page of a chunk of n points (make_cloud's
    chunks: CHUNK_POINTS each, the last the rest)."""
    full, rest = divmod(int(n), CHUNK_POINTS)
    return np.array([CHUNK_POINTS] * full + ([rest] if rest else []), np.int64)


@dataclass
class PreparedChunk:
    """A chunk (row `row` of the streamer's index) ready to upload: the
    packed points pts, surf, lux (pack_points' layout, pages one after the
    other), each page's bounds (P, 2, 3), area (P,) and axis_area (P, 3)
    (PointCloud.chunk_area), and the colours' version they were made with."""

    row: int
    pts: np.ndarray
    surf: np.ndarray
    lux: np.ndarray
    bounds: np.ndarray
    area: np.ndarray
    axis_area: np.ndarray
    version: int

    @property
    def nbytes(self) -> int:
        return int(self.pts.nbytes + self.surf.nbytes + self.lux.nbytes)


def prepare_chunk(db, row: int, chunk: int, n: int, eye: np.ndarray, colours) -> PreparedChunk:
    """chunk_cloud packed for upload (PreparedChunk)."""
    version = colours.version
    rgb, lux = colours.colours(db, chunk, n)
    cloud = chunk_cloud(db, chunk, n, eye, rgb, lux)
    pts, surf, lux = pack_points(cloud)
    area, axis = cloud.chunk_area()
    return PreparedChunk(row, pts, surf, lux, cloud.chunk_bounds, area, axis, version)
