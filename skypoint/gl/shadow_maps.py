"""Adaptive shadow maps in a depth atlas (paper §3.1-3.2), moderngl tier.

One orthographic shadow map ("tile") per light direction and region of
receivers: its x/y extent is fitted in light space to the region's receivers
(so texels stay small), its depth range runs from the receivers' far side to
the top of the scene bounds towards the light (so every possible caster is
in it). Many tiles share one big depth texture, one viewport each, so a pass
renders hundreds of maps and a compute shader reads them all. Triangles are
bucketed into a plan grid of contiguous index ranges; a tile draws only the
buckets whose light-space box meets its own. The still renderer reuses this.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.scene import Scene

#: std430 layout of ShadowTile in shaders/shadow_lookup.glsl: mat4 + 3 vec4 + ivec4.
TILE_FLOATS = 16 + 4 + 4 + 4 + 4


def light_basis(direction: np.ndarray) -> np.ndarray:
    """(3, 3) rows right, up, d: an orthonormal frame with d the unit direction to the light."""
    d = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    right = np.cross(helper, d)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(d, right), d])


@dataclass(frozen=True)
class Tile:
    """One shadow map: light (4, 4) float64 scene -> clip; texel (m); depth_range (m)."""

    light: np.ndarray
    texel: float
    depth_range: float
    box: np.ndarray          # (2, 3) light-space [min, max] (x, y, z) of the map


def fit_tile(receivers: np.ndarray, direction: np.ndarray, scene_corners: np.ndarray, size: int,
             margin: float = 0.0) -> Tile:
    """Tile of `size` texels for receiver box corners (8, 3) and light direction (3,).

    receivers and scene_corners are (8, 3) box corners relative to the scene
    origin; margin (m) widens the x/y extent (room for the normal offset).
    """
    basis = light_basis(direction)
    r = receivers @ basis.T
    s = scene_corners @ basis.T
    lo, hi = r.min(axis=0) - margin, r.max(axis=0) + margin
    half = 0.5 * max(hi[0] - lo[0], hi[1] - lo[1], 1e-3)
    centre = 0.5 * (lo[:2] + hi[:2])
    z_far = lo[2] - 1.0                      # 1 m beyond the farthest receiver
    z_near = max(s[:, 2].max(), hi[2]) + 1.0  # the scene's top towards the light
    depth = z_near - z_far
    m = np.zeros((4, 4))
    m[0, :3] = basis[0] / half
    m[0, 3] = -centre[0] / half
    m[1, :3] = basis[1] / half
    m[1, 3] = -centre[1] / half
    # NDC z = 2 (z_near - z) / depth - 1: nearer the light = smaller depth
    m[2, :3] = -2.0 * basis[2] / depth
    m[2, 3] = 2.0 * z_near / depth - 1.0
    m[3, 3] = 1.0
    box = np.array([[centre[0] - half, centre[1] - half, z_far], [centre[0] + half, centre[1] + half, z_near]])
    return Tile(m, 2.0 * half / size, depth, box)


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the axis-aligned box [lo, hi]."""
    idx = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)])
    return np.where(idx, hi, lo).astype(np.float64)


class TriangleBuckets:
    """The scene's triangles sorted into a plan grid: bucket b holds triangles
    first[b] .. first[b] + count[b] - 1 of `vertices` (T*3, 3) float32, which are
    relative to `origin` (float32 precision: 0.1 mm at 2 km)."""

    def __init__(self, scene: Scene, buckets: int = defaults.SHADOW.buckets):
        corners = scene.corners
        self.origin = 0.5 * (scene.bounds[0] + scene.bounds[1])
        centre = corners.mean(axis=1)
        lo, hi = scene.bounds
        side = max(1, int(np.sqrt(buckets)))
        cell = np.clip(((centre[:, :2] - lo[:2]) / np.maximum(hi[:2] - lo[:2], 1e-9) * side).astype(int), 0, side - 1)
        key = cell[:, 1] * side + cell[:, 0]
        order = np.argsort(key, kind="stable")
        key = key[order]
        c = corners[order] - self.origin
        self.vertices = np.ascontiguousarray(c.reshape(-1, 3), np.float32)
        used = np.unique(key)
        self.first = np.searchsorted(key, used)
        self.count = np.searchsorted(key, used, side="right") - self.first
        tri_lo, tri_hi = c.min(axis=1), c.max(axis=1)
        self.lo = np.minimum.reduceat(tri_lo, self.first, axis=0)
        self.hi = np.maximum.reduceat(tri_hi, self.first, axis=0)
        self.corners = np.stack([box_corners(a, b) for a, b in zip(self.lo, self.hi)])   # (B, 8, 3)
        self.scene_corners = box_corners(lo - self.origin, hi - self.origin)

    def ranges(self, tile: Tile, direction: np.ndarray) -> list[tuple[int, int]]:
        """(first triangle, count) runs of the buckets whose light-space box meets the tile's."""
        ls = self.corners @ light_basis(direction).T           # (B, 8, 3)
        blo, bhi = ls.min(axis=1), ls.max(axis=1)
        hit = np.all(bhi >= tile.box[0], axis=1) & np.all(blo <= tile.box[1], axis=1)
        idx = np.flatnonzero(hit)
        if len(idx) == 0:
            return []
        # merge buckets adjacent in the index order into one draw
        starts, ends = self.first[idx], self.first[idx] + self.count[idx]
        split = np.flatnonzero(starts[1:] != ends[:-1]) + 1
        run_s = np.split(starts, split)
        run_e = np.split(ends, split)
        return [(int(s[0]), int(e[-1] - s[0])) for s, e in zip(run_s, run_e)]


class DepthAtlas:
    """One float depth texture holding many shadow-map tiles, and the program
    that renders bucket ranges of the scene into a tile."""

    def __init__(self, ctx, buckets: TriangleBuckets, size: int = defaults.SHADOW.atlas_texels):
        from skypoint.gl.programs import load_program

        self.ctx, self.size, self.buckets = ctx, int(size), buckets
        self.texture = ctx.depth_texture((self.size, self.size))
        self.texture.compare_func = ""          # read raw depth with texelFetch
        self.texture.filter = (ctx.NEAREST if hasattr(ctx, "NEAREST") else 0x2600,) * 2
        self.fbo = ctx.framebuffer(depth_attachment=self.texture)
        self.program = load_program(ctx, "shadow_depth.glsl")
        self.vbo = ctx.buffer(buckets.vertices.tobytes())
        self.vao = ctx.vertex_array(self.program, [(self.vbo, "3f", "in_pos")])

    def layout(self, tile_size: int) -> list[tuple[int, int]]:
        """Atlas texel origins of the tiles of one pass (row-major)."""
        per = self.size // tile_size
        return [(x * tile_size, y * tile_size) for y in range(per) for x in range(per)]

    def render(self, tiles: list[Tile], directions: np.ndarray, tile_size: int) -> list[tuple[int, int]]:
        """Render each tile's map into its rectangle; returns their origins."""
        ctx = self.ctx
        origins = self.layout(tile_size)[:len(tiles)]
        previous = ctx.fbo                       # restored below: other renderers share the context
        self.fbo.use()
        ctx.disable(ctx.CULL_FACE)
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<"
        self.fbo.clear(depth=1.0)
        u_light = self.program["u_light"]
        for tile, d, (x, y) in zip(tiles, directions, origins):
            self.fbo.viewport = (x, y, tile_size, tile_size)
            u_light.write(tile.light.T.astype(np.float32).tobytes())
            for first, count in self.buckets.ranges(tile, d):
                self.vao.render(self.ctx.TRIANGLES, vertices=3 * count, first=3 * first)
        if isinstance(previous, type(self.fbo)):
            previous.use()
        else:                                    # a standalone context: the default framebuffer
            ctx.detect_framebuffer(0).use()
        return origins

    def release(self) -> None:
        for obj in (self.vao, self.vbo, self.program, self.fbo, self.texture):
            obj.release()


def pack_tiles(tiles: list[Tile], vectors: np.ndarray, weights: np.ndarray, colours: np.ndarray,
               origins: list[tuple[int, int]], tile_size: int, kinds: np.ndarray) -> bytes:
    """std430 bytes of ShadowTile records (shaders/shadow_lookup.glsl)."""
    out = np.zeros((len(tiles), TILE_FLOATS), np.float32)
    ints = out.view(np.int32)
    for k, t in enumerate(tiles):
        out[k, :16] = t.light.T.ravel()                     # column-major mat4
        out[k, 16:19], out[k, 19] = vectors[k], weights[k]
        out[k, 20:23], out[k, 23] = colours[k], t.texel
        ints[k, 24:28] = (origins[k][0], origins[k][1], tile_size, tile_size)
        out[k, 28], out[k, 29] = t.depth_range, kinds[k]
    return out.tobytes()
