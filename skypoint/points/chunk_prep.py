"""One database chunk made ready to draw (no GL here): its points read,
put in Morton and LOD order, given surfels and packed as the renderers
want them (points.cloud.make_cloud, points.pack.pack_points), cut into
pages of CHUNK_POINTS, the renderer's culling chunks. The streamer keeps a
prefix of each page resident; the whole-database cloud made the same way
(cloud_by_chunks) is what streamed frames are checked against.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.db.codec import decode_octahedral
from skypoint.points.cloud import CHUNK_POINTS, PointCloud, make_cloud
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


def chunk_cloud(db, chunk: int, n: int, eye: np.ndarray, colours) -> PointCloud:
    """The PointCloud of one database chunk (its n points acquired from
    `eye`, float32 as cloud_from_database's), coloured by `colours`
    (points.colours.ChunkColours)."""
    cols = db.read_chunk_columns(chunk, n, ["footprint", "normal_oct", "position"])
    rgb, lux = colours.colours(db, chunk, n)
    eyes = np.broadcast_to(np.asarray(eye, np.float32), (n, 3))
    return make_cloud(cols["position"], rgb, cols["footprint"], lux, decode_octahedral(cols["normal_oct"]), eyes,
                      max_splat_px=min(db.max_splat_px, defaults.POINTS.max_splat_px),
                      max_elongation=db.surfel_max_elongation)


def prepare_chunk(db, row: int, chunk: int, n: int, eye: np.ndarray, colours) -> PreparedChunk:
    """chunk_cloud packed for upload (PreparedChunk)."""
    version = colours.version
    cloud = chunk_cloud(db, chunk, n, eye, colours)
    pts, surf, lux = pack_points(cloud)
    area, axis = cloud.chunk_area()
    return PreparedChunk(row, pts, surf, lux, cloud.chunk_bounds, area, axis, version)


def cloud_by_chunks(db, colours, chunk_ids=None) -> PointCloud:
    """Every committed chunk coloured by `colours` (or those of chunk_ids),
    made chunk by chunk as the streamer makes them and joined in id order:
    the whole-database cloud whose frames streaming must reproduce."""
    path = db.camera_path()
    rows = db.chunk_index(db.colouring_id(getattr(colours, "colouring", None)))
    parts = []
    for cid, frame, n in rows[:, :3].astype(np.int64):
        if chunk_ids is None or cid in chunk_ids:
            parts.append(chunk_cloud(db, int(cid), int(n), path.eyes[frame], colours))
    if not parts:
        raise ValueError("no chunks")
    cat = {f: np.concatenate([getattr(p, f) for p in parts])
           for f in ("position", "rgb", "footprint", "lux", "normal", "axis_u", "radii", "chunk_bounds")}
    offsets = np.cumsum([0] + [p.n_points for p in parts])
    start = np.concatenate([p.chunk_start[:-1] + o for p, o in zip(parts, offsets[:-1])] + [offsets[-1:]])
    return PointCloud(cat["position"], cat["rgb"], cat["footprint"], cat["lux"], start.astype(np.int64),
                      cat["chunk_bounds"], cat["normal"], cat["axis_u"], cat["radii"], parts[0].max_splat_px)
