"""The GPU backend (paper §3.1-3.2): shadow maps per sky element and region,
looked up for the points by a compute shader (moderngl tier; import lazily).

For each region of receivers (skypoint/light/regions.py) the elements are
rendered in passes of atlas tiles (one tile per element and jittered copy,
fitted to the region's footprint: docs/visibility.md#shadow-maps), then shaders/illuminance_lookup.glsl adds each kept
element's E_i times its visibility into a float accumulator per point. The
sun gets its own larger tile per region.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.light.regions import make_regions
from skypoint.light.sampling import strata_directions
from skypoint.gl.shadow_maps import DepthAtlas, TriangleBuckets, box_corners, fit_tiles, light_bases, pack_tiles

LOCAL_SIZE = 64


def map_counts(energy: np.ndarray, samples: int, mean: float) -> np.ndarray:
    """(n,) shadow maps per element: at least `samples`, and `mean` per element
    on average shared in proportion to the elements' energy (the error of one
    direction for a whole element grows with its light), at most 16 (the strata)."""
    e = np.asarray(energy, np.float64)
    share = np.ceil(mean * len(e) * e / max(e.sum(), 1e-300))
    return np.clip(share, max(int(samples), 1), 16).astype(np.int64)


def progressive_strata(strata: int) -> np.ndarray:
    """Stratum indices (row x 4 + column) of the 4 x 4 grid in pairs mirrored
    through the element's centre, the pairs spread: every even prefix k has
    its mean at the centre (unbiased; a Bayer order's prefix of 4 sits on one
    sub-lattice, 1/8 of an element off centre) and k = 4 takes one stratum
    per quadrant."""
    side = int(round(np.sqrt(strata)))
    if side != 4:
        return np.arange(strata)
    pairs = [(0, 0), (0, 3), (1, 1), (1, 2), (0, 1), (1, 3), (0, 2), (1, 0)]
    order = []
    for r, c in pairs:
        order += [r * 4 + c, (3 - r) * 4 + (3 - c)]
    return np.array(order)


def fitted_size(extent: float, texel: float, most: int, least: int = 32) -> int:
    """Tile texels (a power of two in [least, most]) for a region `extent` m
    across to get texels of about `texel` m."""
    want = 2 ** int(np.ceil(np.log2(max(extent / texel, 1.0))))
    return int(min(most, max(least, want)))


class GpuVisibility:
    """Shadow-map visibility; keeps the context, buckets and atlas across calls.

    samples: at least this many shadow maps per element, at jittered
    directions inside it; maps_per_element: the mean over the elements,
    shared by energy (map_counts; samples 1 and maps_per_element 1: the
    element's representative direction). regions: "grid" or "view" (with
    viewer=eye, n_regions). tile / sun_tile: the most texels per map side;
    texel_target: the texel (m) each region's tiles are fitted to.
    """

    #: The backend's name (skypoint.backends.VISIBILITY).
    name = "gpu"

    @staticmethod
    def default_residual(samples: int = 1) -> str:
        """The residual estimator "auto" means here: "scaled" (its maps are drawn anyway)."""
        return "scaled"

    def __init__(self, scene, elements, sun, *, samples: int = 1, regions: str = "grid", viewer=None,
                 n_regions: int = 2, tile: int = defaults.SHADOW.tile_texels,
                 sun_tile: int = defaults.SHADOW.sun_tile_texels, atlas: int = defaults.SHADOW.atlas_texels,
                 max_points: int = defaults.SHADOW.region_max_points,
                 min_size: float = defaults.SHADOW.region_min_size_m,
                 max_size: float = defaults.SHADOW.region_max_size_m,
                 min_points: int = defaults.SHADOW.region_min_points,
                 texel_target: float = defaults.SHADOW.texel_target_m,
                 maps_per_element: float = defaults.SHADOW.maps_per_element):
        from skypoint.gl.context import shared_context
        from skypoint.gl.programs import load_compute

        self.ctx = shared_context()
        self.sun = sun
        self.tile, self.sun_tile = int(tile), int(min(sun_tile, atlas))
        self.region_options = dict(regions=regions, viewer=viewer, n_regions=n_regions,
                                   max_points=max_points, min_size=min_size,
                                   max_size=max_size, min_points=min_points)
        self.buckets = TriangleBuckets(scene)
        self.atlas = DepthAtlas(self.ctx, self.buckets, atlas)
        self.program = load_compute(self.ctx, "illuminance_lookup.glsl")
        self.program["u_normal_offset"] = defaults.SHADOW.normal_offset_texels
        self.program["u_slope"] = defaults.SHADOW.slope_bias_texels
        self.program["u_constant"] = defaults.SHADOW.constant_bias_m
        vectors = (elements.directions * elements.energy[:, None]).astype(np.float64)
        # light directions of every map: jittered copies per element, more
        # where the element is bright (map_counts)
        counts = map_counts(elements.energy, samples, maps_per_element)
        table = strata_directions(elements)                       # (n, strata, 3)
        if samples == 1 and maps_per_element <= 1:
            counts[:] = 1
            dirs = [elements.directions[i:i + 1] for i in range(len(elements))]
        else:
            order = progressive_strata(table.shape[1])
            # one map: the element's centre (a single stratum would sit off it)
            dirs = [elements.directions[i:i + 1] if k == 1 else table[i, order[:k]] for i, k in enumerate(counts)]
        self.map_dirs = np.concatenate(dirs).astype(np.float64)
        self.map_vectors = np.repeat(vectors, counts, axis=0)
        self.map_weights = np.repeat(1.0 / counts, counts)
        self.map_colours = np.repeat(np.asarray(elements.colour, np.float64), counts, axis=0)
        self.map_bases = light_bases(self.map_dirs)
        # every map's buckets in its light frame, once (the tiles of all regions cull with them)
        self.map_lo, self.map_hi = self.buckets.light_boxes(self.map_bases)
        if sun is not None:
            self.sun_bases = light_bases(sun.direction[None, :])
            self.sun_lo, self.sun_hi = self.buckets.light_boxes(self.sun_bases)
        self.texel_target = float(texel_target)
        self.texel_sizes: list[float] = []      # of every sky tile rendered, for reports

    def evaluate(self, points: np.ndarray, normals: np.ndarray, threshold: np.ndarray,
                 progress=None) -> tuple[np.ndarray, np.ndarray]:
        """vis_rgb (N, 3) float64 and sun visibility (N,) float32, like RaycastBackend."""
        n = len(points)
        vis = np.zeros((n, 3))
        sun = np.zeros(n, np.float32)
        rel = points - self.buckets.origin
        done = 0
        for idx in make_regions(points, **self.region_options):
            acc = self._region(rel[idx], normals[idx], threshold[idx])
            vis[idx], sun[idx] = acc[:, :3], acc[:, 3]
            done += len(idx)
            if progress is not None:
                progress(done)
        return vis, sun

    def _region(self, p: np.ndarray, nrm: np.ndarray, thr: np.ndarray) -> np.ndarray:
        ctx = self.ctx
        recv = np.zeros((len(p), 8), np.float32)
        recv[:, :3], recv[:, 3] = p, np.minimum(thr, np.float32(3e38))
        recv[:, 4:7] = nrm
        pts = ctx.buffer(recv.tobytes())
        acc = ctx.buffer(np.zeros((len(p), 4), np.float32).tobytes())
        corners = box_corners(p.min(axis=0), p.max(axis=0))
        try:
            pts.bind_to_storage_buffer(0)
            acc.bind_to_storage_buffer(1)
            # which maps any point of the region needs (E_i > 0 for some normal, kept by LOD)
            e = nrm.astype(np.float32) @ self.map_vectors.T.astype(np.float32)
            need = np.flatnonzero(((e > 0) & (e >= recv[:, 3:4])).any(axis=0))
            # tile texels fitted to the region's footprint: as many as give
            # texel_target (a power of two, at most `tile`), so small regions
            # get small tiles and share one atlas pass
            extent = float(np.max(p.max(axis=0) - p.min(axis=0)))
            size = fitted_size(extent, self.texel_target, self.tile)
            per_pass = (self.atlas.size // size) ** 2
            for s in range(0, len(need), per_pass):
                self._pass(need[s:s + per_pass], corners, size, len(p), kind=0)
            if self.sun is not None:
                # the sun's texel as much finer as its tile is larger
                sun_size = fitted_size(extent, self.texel_target * self.tile / self.sun_tile, self.sun_tile)
                self._pass(np.array([-1]), corners, sun_size, len(p), kind=1)
            out = np.frombuffer(acc.read(), np.float32).reshape(-1, 4).astype(np.float64)
        finally:
            pts.release()
            acc.release()
        return out

    def _pass(self, maps: np.ndarray, corners: np.ndarray, size: int, count: int, kind: int) -> None:
        if kind == 1:
            bases, lo, hi = self.sun_bases, self.sun_lo, self.sun_hi
            vectors, weights, colours = self.sun.direction[None, :], np.ones(1), np.ones((1, 3))
        else:
            bases, lo, hi = self.map_bases[maps], self.map_lo[maps], self.map_hi[maps]
            vectors, weights, colours = self.map_vectors[maps], self.map_weights[maps], self.map_colours[maps]
        # margin: the receivers move up to normal_offset texels along their normals
        tiles = fit_tiles(corners, bases, self.buckets.scene_corners, size,
                          margin_texels=2 * defaults.SHADOW.normal_offset_texels)
        if kind == 0:
            self.texel_sizes.extend(tiles.texel.tolist())
        origins = self.atlas.render(tiles, lo, hi, size)
        data = pack_tiles(tiles, vectors, weights, colours, origins, size, np.full(len(tiles), kind))
        buf = self.ctx.buffer(data)
        try:
            buf.bind_to_storage_buffer(2)
            self.atlas.texture.use(location=0)
            self.program["u_atlas"] = 0
            self.program["u_count"] = count
            self.program["u_tiles"] = len(tiles)
            self.program.run(group_x=(count + LOCAL_SIZE - 1) // LOCAL_SIZE)
        finally:
            buf.release()

    def close(self) -> None:
        self.atlas.release()
        self.program.release()
