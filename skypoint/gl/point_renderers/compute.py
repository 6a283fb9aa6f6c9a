"""The "compute" point method: a single-pass compute-shader rasteriser after
Schuetz et al. 2021 (shaders/points_fast.glsl, points_large.glsl: packed
32-bit keys), a fullscreen resolve and its crack fill (points_resolve.glsl);
two passes (points_depth.glsl, points_colour.glsl) above PACKED_MAX_SLOTS
points. See docs/playback.md for the keys, the splats and the crack fill.
"""
from __future__ import annotations

import time

import numpy as np

from skypoint.camera.view import View
from skypoint.gl.point_renderers import base
from skypoint.gl.point_renderers.base import PointRenderer, ProgramSpec
from skypoint.points import pack
from skypoint.points.cloud import CHUNK_POINTS
from skypoint.points.pack import BLOCK_POINTS, frame_blocks, growth_bits
from skypoint.points.view import lod_chunks

_PACKED = {"PACKED": 1}


class ComputePointRenderer(PointRenderer):
    """PointRenderer of the "compute" method (module docstring)."""

    method = "compute"
    PROGRAMS = {
        # the single pass (only the resolve differs between the outputs)
        "fast": ProgramSpec(True, "points_fast.glsl", {}, False),
        "large": ProgramSpec(True, "points_large.glsl", {}, False),
        # the two-pass fallback (only its colour pass differs between the outputs)
        "depth": ProgramSpec(True, "points_depth.glsl", {}, False),
        "colour": ProgramSpec(True, "points_colour.glsl", {}, True),
        # the resolve, packed or two-pass, and its fill pass (points_resolve.glsl's stages)
        "resolve": ProgramSpec(False, "points_resolve.glsl", {}, True),
        "resolve_packed": ProgramSpec(False, "points_resolve.glsl", _PACKED, True),
        "cracks": ProgramSpec(True, "points_resolve.glsl", {}, True),
        "cracks_packed": ProgramSpec(True, "points_resolve.glsl", {**_PACKED, "FILL_STAGE": 1}, True),
        "cracks_commit": ProgramSpec(True, "points_resolve.glsl", {**_PACKED, "FILL_STAGE": 2}, True),
        "cracks_again": ProgramSpec(True, "points_resolve.glsl", {**_PACKED, "FILL_STAGE": 3}, True),
    }

    def _allocate(self, pts: np.ndarray | None, surf: np.ndarray | None, cube: np.ndarray) -> None:
        ctx, cloud = self.ctx, self.cloud
        w, h = self.size
        # per pixel: ~key, RGB9E5 colour, then (linear frames only) lux, depth
        self._pixels = [ctx.buffer(reserve=4 * w * h) for _ in range(4)]
        # a pool's chunks are a PointCloud's (points.cloud.CHUNK_POINTS at most)
        most = CHUNK_POINTS if self.pooled else int(self._chunk_counts.max(initial=1))
        self._groups_per_chunk = -(-most // base.group_slots())
        # the frame's blocks (single pass) or visible chunks (two-pass),
        # grown as needed; (0, 0) entries pad the blocks to whole workgroups
        self._work = ctx.buffer(reserve=8 * max(0 if self.pooled else cloud.n_chunks, 1024))
        # the large-point list: indirect dispatch size (3), count, slots
        self._large = ctx.buffer(reserve=16 + 4 * self._large_slots() + 4)
        # the resolve's crack candidates for its fill pass: dispatch size, count, pixels;
        # the key each filled candidate takes for the second fill (by list index)
        self._cracks = ctx.buffer(reserve=16 + 4 * w * h)
        self._fill_keys = ctx.buffer(reserve=4 * w * h)

    def _large_slots(self) -> int:
        """Slots of the single pass's large-point list."""
        return min(self.cloud.n_points, pack.PACKED_MAX_SLOTS)

    def _slot_limit(self, display: bool) -> int:
        """The most slots a frame's single pass takes (else two passes)."""
        return pack.PACKED_MAX_SLOTS

    def _draw_frame(self, view: View, exposure: float, display: bool, framebuffer, top_rgb: bool) -> None:
        # always into the offscreen target: the resolve's fill pass stores
        # into its textures as images, which a window's framebuffer has not
        target = self._target(display)
        target.use()
        self._draw_compute(view, exposure, display, top_rgb)
        if framebuffer is not None:
            self.ctx.copy_framebuffer(framebuffer, self.display_target() if display else target)
            framebuffer.use()

    def _draw_compute(self, view: View, exposure: float, display: bool, top_rgb: bool) -> None:
        t = self._lap("before", time.perf_counter())
        starts = self._chunk_start
        chunks, drawn = lod_chunks(self._chunk_bounds, self._chunk_counts, self._chunk_area,
                                   self._chunk_axis_area, view, self.lod, BLOCK_POINTS)
        if self._chunk_resident is not None:  # a pool: at most the prefix it holds
            drawn = np.minimum(drawn, self._chunk_resident[chunks])
        blocks = frame_blocks(starts[chunks], self._chunk_counts[chunks], drawn, base.group_slots())
        if len(blocks) * BLOCK_POINTS <= self._slot_limit(display):
            self.points_drawn = int(drawn.sum())
            self._draw_packed(view, exposure, display, blocks, t, top_rgb)
            return
        # too many slots for the packed key: two passes over each chunk's LOD
        # prefix (count | surfel growth, as frame_blocks' words)
        work = np.stack([starts[chunks], drawn.astype(np.uint32) | growth_bits(self._chunk_counts[chunks], drawn)],
                        axis=1).astype(np.uint32)
        self.points_drawn = int(drawn.sum())
        used = self._pixels[:2] if display else self._pixels
        for buf in used:
            buf.clear()  # zero: no key (keys are stored complemented), black
        for binding, buf in zip((2, 3, 6, 7), used):
            buf.bind_to_storage_buffer(binding)
        t = self._lap("cull_clear", t)
        self._write_work(work)
        self._pts.bind_to_storage_buffer(0)
        self._surf.bind_to_storage_buffer(1)
        self._work.bind_to_storage_buffer(4)
        self._lux.bind_to_storage_buffer(5)
        groups = len(work) * self._groups_per_chunk
        for name in ("depth", "colour"):
            prog = self._program(name, display)
            self._uniforms(prog, view, exposure)
            prog.run(groups)
            self.ctx.memory_barrier()
            t = self._lap(f"{name}_pass", t)
        self._resolve(False, view, exposure, display, t)

    def _write_work(self, work: np.ndarray) -> None:
        data = work.tobytes()
        if len(data) > self._work.size:
            self._work.orphan(len(data))
        self._work.write(data)

    def _bind_packed(self, keys, blocks: np.ndarray) -> None:
        """Bind the single pass's buffers: keys, the frame's blocks, the points."""
        keys.bind_to_storage_buffer(2)
        if len(blocks):
            self._write_work(blocks)  # before binding: bind ranges are the size at bind time
        self._pts.bind_to_storage_buffer(0)
        self._surf.bind_to_storage_buffer(1)
        self._work.bind_to_storage_buffer(4)
        self._lux.bind_to_storage_buffer(5)

    def _draw_packed(self, view: View, exposure: float, display: bool, blocks: np.ndarray, t: float,
                     top_rgb: bool) -> None:
        """The single pass (shaders/points_fast.glsl, points_large.glsl) and the
        packed resolve; blocks: (b, 2) uint32 from frame_blocks, b a whole
        number of workgroups' worth, b * BLOCK_POINTS <= _slot_limit."""
        keys = self._pixels[0]
        keys.clear()
        t = self._lap("cull_clear", t)
        self._bind_packed(keys, blocks)
        if len(blocks):
            self._large.write(np.array([0, 1, 1, 0], np.uint32).tobytes())
            self._large.bind_to_storage_buffer(8)
            prog = self._program("fast", False)
            self._uniforms(prog, view, exposure)
            prog.run(len(blocks) * BLOCK_POINTS // base.group_slots())
            self.ctx.memory_barrier()
            t = self._lap("fast_pass", t)
            prog = self._program("large", False)
            self._uniforms(prog, view, exposure)
            prog.run_indirect(self._large)
            self.ctx.memory_barrier()
            t = self._lap("large_pass", t)
        self._resolve(True, view, exposure, display, t)

    def _resolve(self, packed: bool, view: View, exposure: float, display: bool, t: float) -> None:
        """The fullscreen resolve into this renderer's target (the single pass's
        keys when packed, else the two-pass buffers), then its fill pass over
        the crack candidates it listed (shaders/points_resolve.glsl), which
        stores into the target's textures as images."""
        suffix = "_packed" if packed else ""
        self._cracks.write(np.array([0, 1, 1, 0], np.uint32).tobytes())
        self._cracks.bind_to_storage_buffer(10)
        prog = self._program("resolve" + suffix, display)
        self._uniforms(prog, view, exposure)
        self.ctx.disable(self.ctx.DEPTH_TEST)
        self._vao(prog).render(vertices=3)
        self.ctx.memory_barrier()
        t = self._lap("resolve", t)
        for unit, tex in enumerate(self._target(display).color_attachments):
            tex.bind_to_image(unit, read=False, write=True)
        self._fill_keys.bind_to_storage_buffer(11)
        # packed: fill, write the fills' keys, fill what is still empty (two px deep)
        for name in ("cracks_packed", "cracks_commit", "cracks_again") if packed else ("cracks",):
            prog = self._program(name, display)
            self._uniforms(prog, view, exposure)
            prog.run_indirect(self._cracks)
            self.ctx.memory_barrier()
        self._lap("crack_fill", t)

    def release(self) -> None:
        super().release()
        for buf in self._pixels + [self._work, self._large, self._cracks, self._fill_keys]:
            buf.release()
