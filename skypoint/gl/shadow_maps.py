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


def light_bases(directions: np.ndarray) -> np.ndarray:
    """(M, 3, 3) light_basis of each unit direction (M, 3)."""
    return np.stack([light_basis(d) for d in np.asarray(directions, np.float64).reshape(-1, 3)])


@dataclass(frozen=True)
class Tiles:
    """Shadow maps, one row each: light (T, 4, 4) float64 scene -> clip;
    texel (T,) m; depth_range (T,) m; box (T, 2, 3) light-space [min, max]
    (x, y, z) of the map; size (T,) texels a side."""

    light: np.ndarray
    texel: np.ndarray
    depth_range: np.ndarray
    box: np.ndarray
    size: np.ndarray

    def __len__(self) -> int:
        return len(self.texel)


def fit_tiles(receivers: np.ndarray, bases: np.ndarray, scene_corners: np.ndarray, size: int,
              margin_texels: float = 0.0) -> Tiles:
    """Tiles of `size` texels for receiver box corners (8, 3), one per light
    frame of `bases` (M, 3, 3) (light_bases; row 2 the direction to the light).

    receivers and scene_corners are (8, 3) box corners relative to the scene
    origin. The x/y extent is the receivers' in light space widened by
    margin_texels of the tile's own texel on each side (room for the normal
    offset): half' = half + margin_texels * 2 half' / size.
    """
    r = np.einsum("kj,mij->mki", receivers, bases)           # (M, 8, 3) light-space corners
    s = np.einsum("kj,mij->mki", scene_corners, bases)
    lo, hi = r.min(axis=1), r.max(axis=1)
    half = 0.5 * np.maximum(np.maximum(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]), 1e-3)
    half = half / max(1.0 - 2.0 * margin_texels / size, 0.5)
    centre = 0.5 * (lo[:, :2] + hi[:, :2])
    z_far = lo[:, 2] - 1.0                                    # 1 m beyond the farthest receiver
    z_near = np.maximum(s[:, :, 2].max(axis=1), hi[:, 2]) + 1.0   # the scene's top towards the light
    depth = z_near - z_far
    m = np.zeros((len(bases), 4, 4))
    m[:, 0, :3] = bases[:, 0] / half[:, None]
    m[:, 0, 3] = -centre[:, 0] / half
    m[:, 1, :3] = bases[:, 1] / half[:, None]
    m[:, 1, 3] = -centre[:, 1] / half
    # NDC z = 2 (z_near - z) / depth - 1: nearer the light = smaller depth
    m[:, 2, :3] = -2.0 * bases[:, 2] / depth[:, None]
    m[:, 2, 3] = 2.0 * z_near / depth - 1.0
    m[:, 3, 3] = 1.0
    box = np.stack([np.column_stack([centre - half[:, None], z_far]),
                    np.column_stack([centre + half[:, None], z_near])], axis=1)
    return Tiles(m, 2.0 * half / size, depth, box, np.full(len(bases), int(size)))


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

    def light_boxes(self, bases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, B, 3) float32 light-space min and max of every bucket's box, per frame of bases (M, 3, 3)."""
        c, b = self.corners.astype(np.float32), bases.astype(np.float32)
        lo = np.empty((len(b), len(c), 3), np.float32)
        hi = np.empty_like(lo)
        for s in range(0, len(b), 64):              # (64, B, 8, 3) at a time
            ls = np.einsum("bkj,mij->mbki", c, b[s:s + 64])
            lo[s:s + 64], hi[s:s + 64] = ls.min(axis=2), ls.max(axis=2)
        return lo, hi

    def runs(self, boxes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Draw runs of the buckets each tile needs: those whose light-space box
        (lo, hi (T, B, 3), light_boxes of each tile's frame) meets the tile's
        box (T, 2, 3). Returns (T + 1,) offsets into the runs' first triangle
        and triangle count: tile k draws runs offsets[k] .. offsets[k + 1] - 1,
        buckets adjacent in the index order merged into one draw."""
        b = boxes.astype(np.float32)[:, None, :, :]                  # (T, 1, 2, 3)
        hit = ((hi[..., 0] >= b[..., 0, 0]) & (hi[..., 1] >= b[..., 0, 1]) & (hi[..., 2] >= b[..., 0, 2])
               & (lo[..., 0] <= b[..., 1, 0]) & (lo[..., 1] <= b[..., 1, 1]) & (lo[..., 2] <= b[..., 1, 2]))  # (T, B)
        tile, bucket = np.nonzero(hit)
        if not len(tile):                      # no tile meets any geometry (an open sky): nothing to draw
            return np.zeros(len(boxes) + 1, np.int64), np.zeros(0, self.first.dtype), np.zeros(0, self.count.dtype)
        starts, ends = self.first[bucket], self.first[bucket] + self.count[bucket]
        new = np.ones(len(tile), bool)
        new[1:] = (tile[1:] != tile[:-1]) | (starts[1:] != ends[:-1])
        head = np.flatnonzero(new)
        last = np.append(head[1:], len(tile)) - 1
        first, count = starts[head], ends[last] - starts[head]
        offsets = np.searchsorted(tile[head], np.arange(len(boxes) + 1))
        return offsets, first, count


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
        self._layouts: dict[int, list[tuple[int, int]]] = {}

    def layout(self, tile_size: int) -> list[tuple[int, int]]:
        """Atlas texel origins of the tiles of one pass (row-major), kept per tile size."""
        if tile_size not in self._layouts:
            per = self.size // tile_size
            self._layouts[tile_size] = [(x * tile_size, y * tile_size) for y in range(per) for x in range(per)]
        return self._layouts[tile_size]

    def render(self, tiles: Tiles, lo: np.ndarray, hi: np.ndarray, tile_size: int) -> list[tuple[int, int]]:
        """Render each tile's map into its rectangle; lo, hi (T, B, 3): the
        buckets' light-space boxes in each tile's frame. Returns their origins."""
        ctx = self.ctx
        origins = self.layout(tile_size)[:len(tiles)]
        previous = ctx.fbo                       # restored below: other renderers share the context
        self.fbo.use()
        ctx.disable(ctx.CULL_FACE)
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<"
        # clear only the rows of tiles this pass uses (small tiles fill a corner)
        rows = -(-len(origins) // (self.size // tile_size)) * tile_size
        self.fbo.clear(depth=1.0, viewport=(0, 0, self.size, min(rows, self.size)))
        u_light = self.program["u_light"]
        light = np.ascontiguousarray(np.transpose(tiles.light, (0, 2, 1)), np.float32)
        offsets, firsts, counts = self.buckets.runs(tiles.box, lo, hi)
        firsts, counts = (3 * firsts).tolist(), (3 * counts).tolist()
        render, triangles = self.vao.render, self.ctx.TRIANGLES
        for k, (x, y) in enumerate(origins):
            if offsets[k] == offsets[k + 1]:
                continue
            self.fbo.viewport = (x, y, tile_size, tile_size)
            u_light.write(light[k].tobytes())
            for r in range(offsets[k], offsets[k + 1]):
                render(triangles, vertices=counts[r], first=firsts[r])
        if isinstance(previous, type(self.fbo)):
            previous.use()
        else:                                    # a standalone context: the default framebuffer
            ctx.detect_framebuffer(0).use()
        return origins

    def release(self) -> None:
        for obj in (self.vao, self.vbo, self.program, self.fbo, self.texture):
            obj.release()


def pack_tiles(tiles: Tiles, vectors: np.ndarray, weights: np.ndarray, colours: np.ndarray,
               origins: list[tuple[int, int]], tile_size: int, kinds: np.ndarray) -> bytes:
    """std430 bytes of ShadowTile records (shaders/shadow_lookup.glsl)."""
    t = len(tiles)
    out = np.zeros((t, TILE_FLOATS), np.float32)
    ints = out.view(np.int32)
    out[:, :16] = np.transpose(tiles.light, (0, 2, 1)).reshape(t, 16)    # column-major mat4
    out[:, 16:19], out[:, 19] = vectors, weights
    out[:, 20:23], out[:, 23] = colours, tiles.texel
    ints[:, 24:26] = np.asarray(origins, np.int32).reshape(t, 2)
    ints[:, 26:28] = tile_size
    out[:, 28], out[:, 29] = tiles.depth_range, kinds
    return out.tobytes()
