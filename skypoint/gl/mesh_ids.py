"""The mesh's ID buffer for the point renderer's tests and benchmark
(skypoint.testing.points_synthetic): each pixel's triangle, world position and
view depth, drawn offscreen (shaders/points_gbuffer.glsl) — GL tier.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.camera.view import View
from skypoint.gl.context import park_framebuffer
from skypoint.gl.programs import load_program
from skypoint.scene import Scene


@dataclass(frozen=True)
class GBuffer:
    """One frame of the mesh: world (h, w, 3) float32 m, depth (h, w) float32
    view depth m, triangle (h, w) int64 index or -1 where no geometry; top row first."""

    world: np.ndarray
    depth: np.ndarray
    triangle: np.ndarray


class MeshIDRenderer:
    """Renders a Scene's triangle IDs and positions offscreen at one resolution."""

    def __init__(self, ctx, scene: Scene, resolution: tuple[int, int]):
        self.ctx, self.size = ctx, (int(resolution[0]), int(resolution[1]))
        self.prog = load_program(ctx, "points_gbuffer.glsl")
        corners = scene.corners.astype(np.float32).reshape(-1, 3)
        self.vbo = ctx.buffer(corners.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f", "in_pos")])
        self.fbo = ctx.framebuffer([ctx.texture(self.size, 4, dtype="f4"), ctx.texture(self.size, 1, dtype="u4")],
                                   ctx.depth_renderbuffer(self.size))

    def render(self, view: View) -> GBuffer:
        ctx, (w, h) = self.ctx, self.size
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        self.prog["view_proj"].value = tuple(view.view_projection().T.astype(np.float32).ravel())
        self.vao.render()
        ctx.disable(ctx.DEPTH_TEST)
        rgba = np.frombuffer(self.fbo.read(components=4, dtype="f4", attachment=0), np.float32).reshape(h, w, 4)
        tri = np.frombuffer(self.fbo.read(components=1, dtype="u4", attachment=1), np.uint32).reshape(h, w)
        return GBuffer(rgba[::-1, :, :3].copy(), rgba[::-1, :, 3].copy(), tri[::-1].astype(np.int64) - 1)

    def release(self) -> None:
        park_framebuffer(self.ctx)
        for obj in list(self.fbo.color_attachments) + [self.fbo.depth_attachment, self.fbo, self.vao, self.vbo, self.prog]:
            obj.release()
