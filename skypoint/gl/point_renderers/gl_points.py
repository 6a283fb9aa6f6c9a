"""The "points" point method: plain GL_POINTS (shaders/points_naive.glsl)
over a sky background pass, with GL's depth test, where compute shaders are
missing: each point a square around its surfel's ellipse, no crack fill.
"""
from __future__ import annotations

import numpy as np

from skypoint.camera.view import View
from skypoint.gl.point_renderers.base import PointRenderer, ProgramSpec


def resident_runs(first: np.ndarray, count: np.ndarray) -> list[tuple[int, int]]:
    """(first slot, points) of the runs the chunks (first (c,), count (c,))
    make where one ends at the next one's first slot: one draw call each."""
    runs: list[tuple[int, int]] = []
    for a, n in zip(first.tolist(), count.tolist()):
        if n <= 0:
            continue
        if runs and runs[-1][0] + runs[-1][1] == a:
            runs[-1] = (runs[-1][0], runs[-1][1] + n)
        else:
            runs.append((a, n))
    return runs


class GLPointsRenderer(PointRenderer):
    """PointRenderer of the "points" method (module docstring)."""

    method = "points"
    PROGRAMS = {
        "background": ProgramSpec(False, "points_background.glsl", {}, True),
        "naive": ProgramSpec(False, "points_naive.glsl", {}, True),
    }
    depth_buffer = True

    def _allocate(self, pts, surf, cube) -> None:
        self._point_vaos: dict[bool, object] = {}

    def _draw_frame(self, view: View, exposure: float, display: bool, framebuffer, top_rgb: bool) -> None:
        ctx = self.ctx
        fbo = framebuffer if framebuffer is not None else self._target(display)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        bg = self._program("background", display)
        self._uniforms(bg, view, exposure)
        ctx.disable(ctx.DEPTH_TEST)
        self._vao(bg).render(vertices=3)
        prog = self._program("naive", display)
        self._uniforms(prog, view, exposure)
        if display not in self._point_vaos:
            layout = [(self._pts, "3f u", "in_pos", "in_rgb"), (self._surf, "4u", "in_surfel")]
            if not display:
                layout.append((self._lux, "f", "in_lux"))
            self._point_vaos[display] = ctx.vertex_array(prog, layout)
        ctx.enable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
        if self.pooled:  # each run of the resident chunks' slots
            self.points_drawn = 0
            for first, count in resident_runs(self._chunk_start[:-1], self._chunk_resident):
                self._point_vaos[display].render(ctx.POINTS, vertices=count, first=first)
                self.points_drawn += count
        else:
            self._point_vaos[display].render(ctx.POINTS, vertices=self.cloud.n_points)
            self.points_drawn = self.cloud.n_points
        ctx.disable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
