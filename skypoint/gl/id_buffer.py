"""The ID buffer of point acquisition on the GPU (paper §4.1) — GL tier.

Per frame: draw every triangle with its ID (shaders/id_buffer.glsl), clear
the pixels that stored points already cover (shaders/coverage.glsl) and read
the IDs back (skypoint.preprocess.acquire turns each remaining pixel into a
surface point). The coverage state is the set of stored points, uploaded in
their stored encoding, so a run resumed at frame k sees exactly what an
uninterrupted run saw.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.geometry.frustum import block_bounds, blocks_in_view, frustum_planes
from skypoint.geometry.morton import morton_order
from skypoint.scene import Scene

#: Stored points live in SSBO pages of this many (24 B each, 96 MB a page):
#: pages are never copied or reallocated, so memory is what is stored plus at
#: most one page (a doubling buffer would peak at three times the points).
_PAGE_POINTS = 1 << 22
#: Block table and visible list grow by doubling from this many blocks.
_INITIAL_BLOCKS = 1 << 10
#: Bytes per stored point in the coverage SSBO (shaders/coverage.glsl).
_STRIDE = 24
#: Work groups per dispatch are limited to 65535 in x; one block each.
_MAX_GROUPS = 65535


class IdBuffer:
    """Owns the GL objects of acquisition for one scene and camera path: the
    ID buffer and the coverage state (skypoint.preprocess.acquire.Acquirer
    adds the points)."""

    def __init__(self, scene: Scene, path: CameraPath, ctx=None, max_splat_px: int | None = None,
                 max_elongation: float | None = None):
        """max_splat_px: the largest reach (px) a stored point's surfel covers
        (defaults.ACQUIRE.cover_max_splat_px when None); the database's playback draws
        no larger, so smaller costs points and buys tighter silhouettes;
        max_elongation: the surfels' (geometry.surfels.surfel_axes; the database's)."""
        import moderngl

        from skypoint.gl.context import shared_context
        from skypoint.gl.programs import load_compute, load_program

        self.ctx = ctx or shared_context()
        self.scene, self.path = scene, path
        self.max_splat_px = int(defaults.ACQUIRE.cover_max_splat_px if max_splat_px is None else max_splat_px)
        self.max_elongation = float(defaults.ACQUIRE.surfel_max_elongation if max_elongation is None
                                    else max_elongation)
        w, h = path.resolution
        ctx = self.ctx
        self.id_program = load_program(ctx, "id_buffer.glsl")
        self.coverage = load_compute(ctx, "coverage.glsl")
        self._vbo = ctx.buffer(np.ascontiguousarray(scene.vertices, np.float32).tobytes())
        self._ibo = ctx.buffer(np.ascontiguousarray(scene.triangles, np.uint32).tobytes())
        self._vao = ctx.vertex_array(self.id_program, [(self._vbo, "3f", "in_pos")], index_buffer=self._ibo,
                                     index_element_size=4)
        self.id_tex = ctx.texture((w, h), 1, dtype="u4")
        self.id_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.depth_tex = ctx.depth_texture((w, h))
        self.depth_tex.compare_func = ""
        self.fbo = ctx.framebuffer(color_attachments=[self.id_tex], depth_attachment=self.depth_tex)
        self._zeros = bytes(4 * w * h)
        self._pages: list = []             # SSBOs of _PAGE_POINTS points each
        self._page_used = 0                # points in the last page
        # Blocks of the coverage pass (geometry/frustum.py): (first point in its page,
        # count) per block on the GPU; page and bounds on the CPU; and the
        # visible list of this frame.
        self._blocks = ctx.buffer(reserve=8 * _INITIAL_BLOCKS)
        self._visible = ctx.buffer(reserve=4 * _INITIAL_BLOCKS)
        self._block_lo = np.zeros((0, 3))
        self._block_hi = np.zeros((0, 3))
        self._block_page = np.zeros(0, np.int64)
        self.blocks_dispatched = 0
        #: seconds spent per stage over all acquire() calls: id_draw, coverage, numpy
        self.timings = {"id_draw": 0.0, "coverage": 0.0, "numpy": 0.0}
        eyes = np.zeros((path.n_frames, 4), np.float32)
        eyes[:, :3] = path.eyes
        self._eyes = ctx.buffer(eyes.tobytes())
        self.n_points = 0

    # --- coverage state ----------------------------------------------------
    def add_points(self, position: np.ndarray, normal_oct: np.ndarray, area: np.ndarray, frame: int) -> None:
        """Append stored points of one frame: position (n, 3) float32 m,
        normal_oct (n, 2) int16, area (n,) float32 footprint m^2. They go to
        the GPU in Morton order, in blocks of BLOCK_POINTS (geometry/frustum.py); the
        order does not change which pixels they cover."""
        n = int(position.shape[0])
        if n == 0:
            return
        order = morton_order(position, quantise="scale")
        packed = np.empty((n, 6), np.float32)
        packed[:, :3] = np.asarray(position)[order]
        packed[:, 3] = np.ascontiguousarray(np.asarray(normal_oct)[order], "<i2").view("<f4").reshape(n)
        packed[:, 4] = np.asarray(area)[order]
        packed[:, 5] = np.full(n, frame, "<u4").view("<f4")
        done = 0
        while done < n:                    # fill the last page, then open new ones
            if not self._pages or self._page_used == _PAGE_POINTS:
                self._pages.append(self.ctx.buffer(reserve=_STRIDE * _PAGE_POINTS))
                self._page_used = 0
            part = packed[done:done + _PAGE_POINTS - self._page_used]
            self._pages[-1].write(part.tobytes(), offset=_STRIDE * self._page_used)
            self._add_blocks(part[:, :3], self._page_used, len(self._pages) - 1)
            self._page_used += len(part)
            done += len(part)
        self.n_points += n

    def _add_blocks(self, position: np.ndarray, first_in_page: int, page: int) -> None:
        """Blocks of consecutive points (m, 3) stored from `first_in_page` on."""
        first, lo, hi = block_bounds(position)
        table = np.empty((len(first), 2), "<u4")
        table[:, 0] = first + first_in_page
        table[:, 1] = np.diff(np.append(first, len(position)))
        n_blocks = len(self._block_lo)
        self._blocks = self._fit(self._blocks, 8 * n_blocks, table.nbytes)
        self._blocks.write(table.tobytes(), offset=8 * n_blocks)
        self._block_lo = np.concatenate([self._block_lo, lo])
        self._block_hi = np.concatenate([self._block_hi, hi])
        self._block_page = np.concatenate([self._block_page, np.full(len(first), page, np.int64)])

    def _fit(self, buf, used: int, more: int):
        """`buf` if it has room for `more` bytes after `used`, else a buffer
        of twice the size or more holding its first `used` bytes."""
        if used + more <= buf.size:
            return buf
        size = buf.size
        while size < used + more:
            size *= 2
        bigger = self.ctx.buffer(reserve=size)
        if used:
            self.ctx.copy_buffer(bigger, buf, used)
        buf.release()
        return bigger

    # --- one frame -----------------------------------------------------------
    def _mvp(self, k: int) -> bytes:
        return self.path.view_projection(k).T.astype("f4").tobytes()

    def render_ids(self, k: int, cover: bool = True) -> np.ndarray:
        """(h, w) uint32 triangle index + 1 seen at each pixel of frame k, top
        row first; with `cover`, 0 also where stored points cover the pixel."""
        self.draw_ids(k)
        return self.finish_ids(k, cover)

    def draw_ids(self, k: int) -> None:
        """Draw frame k's triangle IDs (render_ids' first half; finish_ids reads them)."""
        import moderngl

        ctx = self.ctx
        self.fbo.use()
        self.id_tex.write(self._zeros)     # ID 0 = nothing (an explicit write: integer target)
        self.fbo.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        ctx.depth_func = "<"
        self.id_program["mvp"].write(self._mvp(k))
        self.id_program["first_id"].value = 0
        self._vao.render(moderngl.TRIANGLES)

    def finish_ids(self, k: int, cover: bool) -> np.ndarray:
        """render_ids' second half, after draw_ids(k)."""
        if cover and self.n_points:
            self._run_coverage(k)
        w, h = self.path.resolution
        return np.frombuffer(self.id_tex.read(), np.uint32).reshape(h, w)[::-1].copy()

    def depth(self) -> np.ndarray:
        """(h, w) float32 window depth [0, 1] of the last rendered frame, top row first."""
        w, h = self.path.resolution
        return np.frombuffer(self.depth_tex.read(), np.float32).reshape(h, w)[::-1].copy()

    def _run_coverage(self, k: int) -> None:
        """Clear the pixels of frame k that stored points cover: one work
        group per block whose bounds can reach the image (geometry/frustum.py)."""
        cs, path = self.coverage, self.path
        w, h = path.resolution
        right, up, fwd = path.basis(k)
        tan = float(np.tan(np.radians(path.fov_y) / 2))
        half = (tan * path.aspect, tan)
        # the shader's own per-point frustum margin: a splat reaches max_radius + 1 px out
        margin = tuple(1.0 + 2.0 * (self.max_splat_px + 1) / s for s in (w, h))
        planes = frustum_planes(path.eyes[k], right, up, fwd, half, margin, path.near)
        visible = blocks_in_view(self._block_lo, self._block_hi, path.eyes[k], planes)
        self.blocks_dispatched = len(visible)
        if len(visible) == 0:
            return
        # one visible list, grouped by page (blocks were added page by page,
        # so block order is page order already)
        page = self._block_page[visible]
        self._visible = self._fit(self._visible, 0, 4 * len(visible))
        self._visible.write(visible.astype("<u4").tobytes())
        cs["mvp"].write(self._mvp(k))
        for name, vec in (("eye", path.eyes[k]), ("right", right), ("up", up), ("forward", fwd)):
            cs[name].value = tuple(float(x) for x in vec)
        cs["half_extent"].value = half
        cs["size"].value = (w, h)
        cs["near_plane"].value = path.near
        cs["far_plane"].value = path.far
        cs["depth_rel"].value = defaults.ACQUIRE.cover_depth_rel
        cs["pixel_angle"].value = pixel_angle(path)
        cs["min_facing"].value = defaults.ACQUIRE.cover_min_facing_cos
        cs["min_cos"].value = defaults.ACQUIRE.footprint_min_cos
        cs["max_elongation"].value = self.max_elongation
        cs["max_radius"].value = self.max_splat_px
        self.depth_tex.use(location=1)
        cs["depth_tex"].value = 1
        self._eyes.bind_to_storage_buffer(1)
        self._blocks.bind_to_storage_buffer(2)
        self._visible.bind_to_storage_buffer(3)
        self.id_tex.bind_to_image(0, read=False, write=True)
        bounds = np.searchsorted(page, np.arange(len(self._pages) + 1))
        for p, (start, stop) in enumerate(zip(bounds[:-1], bounds[1:])):
            self._pages[p].bind_to_storage_buffer(0)
            for first in range(int(start), int(stop), _MAX_GROUPS):
                cs["first_visible"].value = first
                cs.run(group_x=min(_MAX_GROUPS, int(stop) - first))
        self.ctx.memory_barrier()

    def release(self) -> None:
        # Bind framebuffer 0 first: moderngl re-binds the "current" framebuffer
        # when it makes a new one, which must not be this released one.
        self.ctx.detect_framebuffer(0).use()
        for obj in (self._vao, self._vbo, self._ibo, self.fbo, self.id_tex, self.depth_tex, *self._pages, self._eyes,
                    self._blocks, self._visible,
                    self.id_program, self.coverage):
            obj.release()


def pixel_angle(path: CameraPath) -> float:
    """Angular size (rad) of one pixel at the image centre."""
    return float(2 * np.tan(np.radians(path.fov_y) / 2) / path.resolution[1])
