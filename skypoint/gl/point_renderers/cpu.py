"""The "cpu" point method: the compute method's keys and display frames from
compiled loops (skypoint.points.cpu), which on software GL beat a compute
shader on the same cores (docs/playback.md#cpu-rasteriser). Display frames
are resolved there too and go up as a texture only when a window shows them;
linear frames take the GL resolve of the cpu keys (or the compute method's
two passes above PACKED_MAX_SLOTS points).
"""
from __future__ import annotations

import time

import numpy as np

from skypoint import defaults
from skypoint.camera.view import View
from skypoint.gl.point_renderers import base
from skypoint.gl.point_renderers.compute import ComputePointRenderer
from skypoint.points import pack
from skypoint.points.cpu import CpuRasteriser, needs_compiling
from skypoint.points.cpu_keys import WIDE_MAX_SLOTS, wide_to_packed


class CpuPointRenderer(ComputePointRenderer):
    """PointRenderer of the "cpu" method (module docstring)."""

    method = "cpu"

    #: the GL buffers and the rasteriser's copy: 9 float32 coordinates and
    #: surfel halves, the RGB9E5 colour and its sRGB (CpuRasteriser)
    bytes_per_point = base.PointRenderer.bytes_per_point + 36 + 4 + 4

    def _allocate(self, pts: np.ndarray | None, surf: np.ndarray | None, cube: np.ndarray) -> None:
        #: the last display frame, else None: (h, w, 4) bottom row first, or
        #: render_srgb's (h, w, 3) top row first; and whether it waits to go
        #: up into the display target (display_target)
        self._cpu_image: np.ndarray | None = None
        self._cpu_pending = False
        if pts is None:  # a pool
            self._cpu = CpuRasteriser.empty(self.cloud.n_points, self.has_normal, self.size, cube)
        else:
            self._cpu = CpuRasteriser(pts, surf, self.has_normal, self.size, cube)
        self.compiles_first_frame = needs_compiling()
        super()._allocate(pts, surf, cube)

    def write_points(self, first: int, pts: np.ndarray, surf: np.ndarray, lux: np.ndarray) -> None:
        super().write_points(first, pts, surf, lux)
        self._cpu.write(first, pts, surf)

    def move_points(self, src: int, dst: int, n: int) -> None:
        super().move_points(src, dst, n)
        self._cpu.move(src, dst, n)

    def _large_slots(self) -> int:
        return 0  # the cpu single pass draws its large points itself

    def _slot_limit(self, display: bool) -> int:
        # display frames keep 32-bit slots (points.cpu_keys' wide keys)
        return WIDE_MAX_SLOTS if display else pack.PACKED_MAX_SLOTS

    def _draw_compute(self, view: View, exposure: float, display: bool, top_rgb: bool) -> None:
        self._cpu_image, self._cpu_pending = None, False
        super()._draw_compute(view, exposure, display, top_rgb)

    def _draw_packed(self, view: View, exposure: float, display: bool, blocks: np.ndarray, t: float,
                     top_rgb: bool) -> None:
        """The single pass here; display frames resolved here too, linear
        frames' keys uploaded for the GL resolve."""
        t = self._lap("cull_clear", t)
        uniforms = self._uniform_dict(view, exposure)
        cpu_keys = self._cpu.keys(blocks, uniforms, defaults.POINTS.fast_splat_px, base.MEDIUM_PX,
                                  defaults.POINTS.key_dist_bias)
        t = self._lap("cpu_splat", t)
        if display:  # and the resolve; the frame goes up as a texture when shown (display_target)
            image = self._cpu.display(cpu_keys, blocks, exposure, view.ray_basis(), uniforms["depth_scale"],
                                      defaults.POINTS.hole_fill_neighbours, defaults.POINTS.depth_tolerance,
                                      top_rgb)
            self._lap("cpu_resolve", t)
            self._cpu_image, self._cpu_pending = image, True
            return
        keys = self._pixels[0]
        keys.write(wide_to_packed(cpu_keys))  # linear frames: the GL resolve
        self._bind_packed(keys, blocks)
        self._resolve(True, view, exposure, display, t)

    def display_target(self):
        """The framebuffer holding the last display frame: the cpu frame goes
        up into its texture here, when first asked for (a window shows it;
        render_srgb and export read the frame itself, so theirs never goes up)."""
        target = self._target(True)
        if self._cpu_pending:
            t = time.perf_counter()
            image = self._cpu_image
            if image.shape[2] == 3:  # render_srgb's (top row first): as a GL texture's rows
                image = np.concatenate([image[::-1], np.full(image.shape[:2] + (1,), 255, np.uint8)], axis=2)
            target.color_attachments[0].write(image)
            self._cpu_pending = False
            self._lap("upload", t)
        return target

    def render_srgb(self, view: View, exposure: float) -> np.ndarray:
        """(h, w, 3) uint8 sRGB frame, top row first (the window's image)."""
        self._draw(view, exposure, True, None, True)
        if self._cpu_image is not None:  # resolved here, top row first
            return self._cpu_image
        return self._read_srgb()
