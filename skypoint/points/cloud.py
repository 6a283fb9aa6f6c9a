"""Points as the renderer wants them (no GL here): plain arrays in chunks of
CHUNK_POINTS along a Morton curve, with bounds for CPU frustum culling and
point LOD. Inside a chunk the points run coarse to fine (lod_order), so any
prefix is an even subset that a far chunk can draw (points.view.lod_chunks).
The renderer takes a PointCloud, not the database, so it can be tested on
synthetic points and fed from any source. See docs/playback.md#lod.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.geometry.morton import morton_order
from skypoint.geometry.surfels import surfel_axes
from skypoint.jit import numba

#: Database fields a PointCloud is read from.
CLOUD_FIELDS = ("position", "normal", "rgb", "footprint", "lux", "frame")
#: Points per culling chunk (defaults.POINTS.chunk_points says why 1024).
CHUNK_POINTS = defaults.POINTS.chunk_points


@dataclass(frozen=True)
class PointCloud:
    """Coloured surface points.

    position: (n, 3) float32 metres. rgb: (n, 3) float32 linear pixel value,
    cd/m^2. footprint: (n,) float32 m^2, the surface area a point stands for.
    lux: (n,) float32 illuminance (sky + sun), or None.
    normal: (n, 3) float32 unit normals, or None (splats then face the viewer).
    axis_u: (n, 3) float32 unit major axis of each point's surfel, radii:
    (n, 2) float32 its semi-axes (m): the ellipse through the corners of the
    pixel that acquired it, on its tangent plane (skypoint.testing.coverage, the
    rule the database's acquisition used); None without normals.
    chunk_start: (c + 1,) int64 offsets of the culling chunks (consecutive runs;
    inside each the points are in lod_order, so any prefix is an even subset).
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
    #: the largest reach (px) a splat is drawn with: the database's own
    #: (the reach its acquisition covered with), else defaults.POINTS.max_splat_px
    max_splat_px: int = defaults.POINTS.max_splat_px

    @property
    def n_points(self) -> int:
        return int(self.position.shape[0])

    @property
    def n_chunks(self) -> int:
        return int(self.chunk_bounds.shape[0])

    @property
    def chunk_counts(self) -> np.ndarray:
        """(c,) int64 points per chunk."""
        return np.diff(self.chunk_start)

    def chunk_area(self) -> tuple[np.ndarray, np.ndarray]:
        """The surface each chunk stands for, for point LOD (points.view.lod_chunks):
        (c,) float64 m^2, its area, and (c, 3) its area projected along x, y
        and z (the sum of area x |normal_x|, |normal_y|, |normal_z|).

        Per axis min(footprints, max(surfels, the box's face)), the area
        min(footprints, max(surfels, the axes' sum)): an upper bound from the
        two estimates of chunk_area_sums. Without normals: the footprints.
        Why both: docs/playback.md#lod."""
        sums = self.chunk_area_sums()
        foot_area, foot_axis = sums["footprints"]
        if "surfels" not in sums:
            return foot_area, foot_axis
        surf_area, surf_axis = sums["surfels"]
        e = (self.chunk_bounds[:, 1] - self.chunk_bounds[:, 0]).astype(np.float64)
        face = np.stack([e[:, 1] * e[:, 2], e[:, 0] * e[:, 2], e[:, 0] * e[:, 1]], axis=1)
        axis_area = np.minimum(foot_axis, np.maximum(surf_axis, face))
        return np.minimum(foot_area, np.maximum(surf_area, axis_area.sum(axis=1))), axis_area

    def chunk_area_sums(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The two estimates chunk_area combines, each (area (c,), its
        projections (c, 3)) as chunk_area returns: "footprints", the sums
        of the points' footprints, and, with normals, "surfels", of their
        surfels' 2 ru rv (one compiled pass each, with no float64 copies of
        the normals)."""
        c = self.n_chunks
        if self.normal is None:
            if not c:
                return {"footprints": (np.zeros(0), np.zeros((0, 3)))}
            area = np.add.reduceat(self.footprint.astype(np.float64), self.chunk_start[:-1])
            return {"footprints": (area, np.repeat(area[:, None], 3, axis=1))}
        out = {}
        radii = self.radii if self.radii is not None else np.zeros((0, 2), np.float32)
        for name in ("footprints", "surfels") if self.radii is not None else ("footprints",):
            area, axis = np.zeros(c), np.zeros((c, 3))
            _chunk_sums(self.chunk_start, self.footprint, radii, self.normal, name == "surfels", area, axis)
            out[name] = (area, axis)
        return out


@numba.njit(cache=True)
def _chunk_sums(start, footprint, radii, normal, surfels, area, axis):
    """Per chunk c (points start[c]:start[c + 1]): area[c] = the sum of each
    point's weight (its footprint, or its surfel's 2 ru rv), axis[c] = of
    weight x |normal| per axis."""
    for c in range(len(start) - 1):
        s, sx, sy, sz = 0.0, 0.0, 0.0, 0.0
        for i in range(start[c], start[c + 1]):
            w = 2.0 * float(radii[i, 0]) * float(radii[i, 1]) if surfels else float(footprint[i])
            s += w
            sx += w * abs(float(normal[i, 0]))
            sy += w * abs(float(normal[i, 1]))
            sz += w * abs(float(normal[i, 2]))
        area[c], axis[c, 0], axis[c, 1], axis[c, 2] = s, sx, sy, sz


#: Points per block of make_cloud's and pack_points' float64 work: their
#: temporaries stay a few tens of MB however many points there are (a
#: whole-array pass would hold several float64 copies of every point).
BUILD_BLOCK = 1 << 18


def lod_order(n: int, chunk: int) -> np.ndarray:
    """(n,) int64 permutation of 0..n-1 that keeps runs of `chunk` in place and
    orders each run for LOD: index i of a run (bits = log2 of the run
    length) is on level bits - trailing zeros of i (0 for i = 0), levels
    coarse to fine, each level in its original order. So a prefix holding
    levels 0..L is every 2^(bits - L)-th point of the run, evenly spread,
    and consecutive points stay near each other along the run (a level in
    Morton order: the renderer's SIMD lanes then touch nearby pixels). A
    prefix that ends inside a level is twice as dense over the part of the
    run that level has reached: at least half its mean density everywhere.
    Every full run has the same order, so it is worked out once and
    repeated."""
    chunk = max(chunk, 1)
    bits = max(int(chunk - 1).bit_length(), 1)
    full, rest = divmod(n, chunk)
    out = np.empty(n, np.int64)
    if full:
        out[:full * chunk] = (np.arange(full, dtype=np.int64)[:, None] * chunk + _run_order(chunk, bits)).ravel()
    if rest:
        out[full * chunk:] = full * chunk + _run_order(rest, bits)
    return out


def _run_order(m: int, bits: int) -> np.ndarray:
    """lod_order within one run of m points (bits: the full run's)."""
    local = np.arange(m, dtype=np.int64)
    tz = np.full(m, bits, np.int64)  # i = 0: level 0
    for b in range(bits - 1, -1, -1):
        tz = np.where((local != 0) & (local % (1 << b) == 0) & (tz == bits), b, tz)
    level = bits - tz
    level[local == 0] = 0
    return np.lexsort((local, level))


def make_cloud(position: np.ndarray, rgb: np.ndarray, footprint: np.ndarray, lux: np.ndarray | None = None,
               normal: np.ndarray | None = None, acquired_from: np.ndarray | None = None,
               chunk: int = CHUNK_POINTS, max_splat_px: int | None = None,
               max_elongation: float | None = None) -> PointCloud:
    """Sort points in Morton order, chunk them, order each chunk for LOD
    (lod_order). Arrays as in PointCloud
    (any float dtype; copied to float32). acquired_from: (n, 3) eye of the
    frame that acquired each point (shapes its surfel); None: a facing disc.
    max_splat_px: PointCloud's (defaults.POINTS.max_splat_px when None); max_elongation: the
    surfels' cap (geometry.surfels.surfel_axes; its default when None). The surfels
    are worked out BUILD_BLOCK points at a time."""
    if not 1 <= chunk <= 0xFFFF:  # the renderer packs a chunk's count in 16 bits
        raise ValueError(f"chunk must be 1..65535 points, got {chunk}")
    position = np.asarray(position, np.float32).reshape(-1, 3)
    n = position.shape[0]
    order = morton_order(position, quantise="divide")[lod_order(n, chunk)]
    position = position[order]
    rgb = np.asarray(rgb, np.float32).reshape(n, 3)[order]
    footprint = np.asarray(footprint, np.float32).reshape(n)[order]
    if lux is not None:
        lux = np.asarray(lux, np.float32).reshape(n)[order]
    axis_u = radii = None
    if normal is not None:
        normal = np.asarray(normal, np.float32).reshape(n, 3)[order]
        eyes = None if acquired_from is None else np.asarray(acquired_from).reshape(n, 3)
        axis_u, radii = np.empty((n, 3), np.float32), np.empty((n, 2), np.float32)
        for a in range(0, n, BUILD_BLOCK):
            b = min(a + BUILD_BLOCK, n)
            p = position[a:b].astype(np.float64)
            eye = p + normal[a:b] if eyes is None else np.asarray(eyes[order[a:b]], np.float64)
            u, _, ru, rv = surfel_axes(p, normal[a:b], footprint[a:b], eye, max_elongation)
            axis_u[a:b], radii[a:b, 0], radii[a:b, 1] = u, ru, rv
    del order
    starts = np.arange(0, n, chunk, dtype=np.int64)
    chunk_start = np.append(starts, n).astype(np.int64)
    if n:
        lo = np.minimum.reduceat(position, starts, axis=0)
        hi = np.maximum.reduceat(position, starts, axis=0)
        bounds = np.stack([lo, hi], axis=1).astype(np.float32)
    else:
        bounds = np.zeros((0, 2, 3), np.float32)
    return PointCloud(position, rgb, footprint, lux, chunk_start, bounds, normal, axis_u, radii,
                      int(defaults.POINTS.max_splat_px if max_splat_px is None else max_splat_px))


def join_clouds(parts: list[PointCloud]) -> PointCloud:
    """Clouds one after the other, each keeping its own chunks (their order
    and LOD order unchanged); a field's parts are let go once joined. The
    first part's max_splat_px."""
    if not parts:
        return make_cloud(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros(0, np.float32))
    offsets = np.cumsum([0] + [p.n_points for p in parts])
    start = np.concatenate([p.chunk_start[:-1] + o for p, o in zip(parts, offsets[:-1])] + [offsets[-1:]])
    fields = {f: [getattr(p, f) for p in parts] for f in ("position", "rgb", "footprint", "lux", "normal", "axis_u",
                                                         "radii", "chunk_bounds")}
    reach = parts[0].max_splat_px
    parts.clear()
    cat = {}
    for f in list(fields):
        arrays = fields.pop(f)
        cat[f] = None if any(a is None for a in arrays) else np.concatenate(arrays)
        del arrays
    return PointCloud(cat["position"], cat["rgb"], cat["footprint"], cat["lux"], start.astype(np.int64),
                      cat["chunk_bounds"], cat["normal"], cat["axis_u"], cat["radii"], reach)


def chunk_cloud(db, chunk: int, n: int, eye: np.ndarray, rgb: np.ndarray, lux: np.ndarray) -> PointCloud:
    """The PointCloud of one database chunk: its n points, acquired from
    `eye` (float32, as the surfels were at acquisition), coloured rgb, lux."""
    cols = db.read_chunk_points(chunk, n)
    eyes = np.broadcast_to(np.asarray(eye, np.float32), (n, 3))
    return make_cloud(cols["position"], rgb, cols["footprint"], lux, cols["normal"], eyes,
                      max_splat_px=min(db.max_splat_px, defaults.POINTS.max_splat_px),
                      max_elongation=db.surfel_max_elongation)


def cloud_from_database(db, colouring: str | None = None, frames=None) -> PointCloud:
    """Every point of an open skypoint database that the colouring (default:
    the latest complete one) has coloured, in a PointCloud made chunk by
    chunk: each database chunk (a frame's points) in Morton and LOD order on
    its own, joined in chunk order, exactly as streaming playback makes the
    chunks it keeps (points.stream), so the two draw the same frames.
    frames: only the chunks of these frames. Raises DatabaseError (from the
    reader) when it has no colours."""
    cid = db.colouring_id(colouring)
    eyes = db.camera_path().eyes.astype(np.float32)
    parts = []
    for chunk, frame, n in db.chunk_index(cid)[:, :3].astype(np.int64):
        if frames is not None and frame not in frames:
            continue
        light = db.read_chunk_light(cid, int(chunk), int(n))
        parts.append(chunk_cloud(db, int(chunk), int(n), eyes[frame], light["rgb"],
                                 light["sky_lux"] + light["sun_lux"]))
    return join_clouds(parts)
