"""The point renderer (paper §4.3, playback): draws a PointCloud from a View
with the sky behind it, fast on llvmpipe and on real GPUs.

Two methods, chosen by name:
- "compute": a compute-shader rasteriser after Schuetz et al. (2021) in its
  32-bit two-pass form (depth by atomicMin, then colour averaged over the
  points within POINT_DEPTH_TOLERANCE of the nearest), then a fullscreen
  resolve that fills 1-2 px cracks and shows the sky. 64-bit atomics would
  save one pass, but llvmpipe lacks them and the two-pass form anti-aliases.
- "points": plain GL_POINTS with the same splat size, the fallback where
  compute shaders are missing and the baseline of bench/playback.py.

Splats: a point covers a square of round(sqrt(footprint) * focal / depth)
pixels (1 on the frame that acquired it, more when the viewer comes closer,
at most MAX_SPLAT_PX). Writing the whole square from the compute shader keeps
surfaces closed near the viewer at a cost that grows only for the few points
close to it; the cheap depth-aware crack fill in the resolve catches the
1-px gaps that sub-pixel camera motion leaves between 1-px splats.

Data stays resident: positions and colours are uploaded once; per frame only
the list of visible chunks goes up and only the final image comes back.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.render.points_cloud import PointCloud
from skypoint.render.points_view import View, visible_chunks

METHODS = ("compute", "points")
#: Workgroup size and points per thread of the compute passes (issue 6: 128-256).
LOCAL = 128
PER_THREAD = 8


def octahedral8(normal: np.ndarray) -> np.ndarray:
    """(n, 3) unit vectors -> (n, 2) int8 octahedral coordinates (snorm8, ~1
    degree: plenty for sizing splats; GLSL unpackSnorm4x8 reads them)."""
    v = np.asarray(normal, np.float64)
    v = v / np.maximum(np.abs(v).sum(axis=1, keepdims=True), 1e-300)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    fx = np.where(z < 0, (1 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(z < 0, (1 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    return np.round(np.clip(np.stack([fx, fy], axis=1), -1, 1) * 127.0).astype(np.int8)


def pack_points(cloud: PointCloud) -> tuple[np.ndarray, np.ndarray]:
    """GPU layout: (n, 5) uint32 [x, y, z float bits, snorm8 octahedral normal
    | octahedral surfel axis << 16, half major | half minor semi-axis << 16]
    and (n, 2) uint32 half-float pairs (r, g), (b, lux/pi). Lux is divided by
    pi so sunlit values (~1e5 lux) fit a half float (max 65504). Without
    normals word 3 is 0 and word 4 holds half sqrt(footprint) (a facing square)."""
    n = cloud.n_points
    pos = np.zeros((n, 5), np.uint32)
    pos[:, :3] = cloud.position.astype(np.float32).view(np.uint32)
    if cloud.normal is not None:
        oct_ = np.concatenate([octahedral8(cloud.normal), octahedral8(cloud.axis_u)], axis=1)
        pos[:, 3] = oct_.view(np.uint32).reshape(n)
        pos[:, 4] = np.minimum(cloud.radii, 65000.0).astype(np.float16).view(np.uint32).reshape(n)
    else:
        half = np.zeros((n, 2), np.float16)
        half[:, 0] = np.sqrt(np.maximum(cloud.footprint, 0.0))
        pos[:, 4] = half.view(np.uint32).reshape(n)
    lux = np.zeros(n, np.float32) if cloud.lux is None else cloud.lux / np.float32(np.pi)
    halves = np.empty((n, 4), np.float16)
    halves[:, :3] = np.minimum(cloud.rgb, 65000.0)
    halves[:, 3] = np.minimum(lux, 65000.0)
    return pos, halves.view(np.uint32).reshape(n, 2)


_PARKING: dict[int, object] = {}


def _park(ctx) -> None:
    """Bind a 1x1 framebuffer kept for the context's lifetime."""
    key = id(ctx)
    if key not in _PARKING:
        _PARKING[key] = ctx.framebuffer([ctx.renderbuffer((1, 1))])
    _PARKING[key].use()


class Frame:
    """One rendered frame, top row first.

    linear: (h, w, 3) float32 cd/m^2; lux: (h, w) float32 (0 where sky);
    coverage: (h, w) float32, 1 a point, 0.5 a filled crack, 0 sky;
    depth: (h, w) float32 view depth (m) of the nearest point, 0 where sky."""

    def __init__(self, linear: np.ndarray, lux: np.ndarray, coverage: np.ndarray, depth: np.ndarray):
        self.linear, self.lux, self.coverage, self.depth = linear, lux, coverage, depth


class PointRenderer:
    """Draws one PointCloud at a fixed resolution (w, h) into offscreen targets
    or into the bound framebuffer (play's window).

    ctx: a moderngl context (skypoint.gl.context.shared_context() headless).
    sky_table: (hs, ws, 3) float32 lat-long sky map (points_sky.sky_map).
    method: "compute" or "points".
    """

    def __init__(self, ctx, cloud: PointCloud, resolution: tuple[int, int], sky_table: np.ndarray,
                 method: str = "compute"):
        if method not in METHODS:
            raise InputError(f"unknown point method '{method}'; valid: {', '.join(METHODS)}")
        self.ctx, self.cloud, self.method = ctx, cloud, method
        self.size = (int(resolution[0]), int(resolution[1]))
        self.points_drawn = 0
        pos, col = pack_points(cloud)
        # at least 16 bytes: GL buffers may not be empty
        self._pos = ctx.buffer(pos.tobytes() or bytes(16))
        self._col = ctx.buffer(col.tobytes() or bytes(16))
        h, w = sky_table.shape[:2]
        self._sky = ctx.texture((w, h), 3, np.ascontiguousarray(sky_table, np.float32).tobytes(), dtype="f4")
        self._sky.repeat_y = False
        self._programs: dict[tuple[str, bool], object] = {}
        self._targets: dict[bool, object] = {}
        if method == "compute":
            w, h = self.size
            self._depth = ctx.buffer(reserve=4 * w * h)
            self._accum = ctx.buffer(reserve=20 * w * h)
            self._work = ctx.buffer(reserve=8 * max(cloud.n_chunks, 1))
            self._groups_per_chunk = defaults.POINT_CHUNK // (LOCAL * PER_THREAD)
        else:
            self._point_vaos: dict[bool, object] = {}

    # --- programs and targets ------------------------------------------------
    def _defines(self, display: bool) -> dict[str, object]:
        d: dict[str, object] = {"LOCAL": LOCAL, "PER_THREAD": PER_THREAD,
                                "GROUPS_PER_CHUNK": defaults.POINT_CHUNK // (LOCAL * PER_THREAD),
                                "DEPTH_TOL": f"{defaults.POINT_DEPTH_TOLERANCE:.6f}",
                                "ACCUM_SCALE": f"{defaults.POINT_ACCUM_SCALE:.1f}",
                                "ACCUM_MAX": f"{defaults.POINT_ACCUM_MAX:.1f}",
                                "FILL_MIN": defaults.HOLE_FILL_NEIGHBOURS}
        if display:
            d["DISPLAY"] = 1
        return d

    def _program(self, name: str, display: bool):
        key = (name, display)
        if key not in self._programs:
            from skypoint.gl.programs import load_compute, load_program

            if name in ("depth", "colour"):
                self._programs[key] = load_compute(self.ctx, f"points_{name}.glsl", self._defines(False))
            else:
                self._programs[key] = load_program(self.ctx, f"points_{name}.glsl", self._defines(display))
        return self._programs[key]

    def _target(self, display: bool):
        """Offscreen framebuffer: rgba8 (display) or rgba32f + r32f coverage (linear)."""
        if display not in self._targets:
            ctx, size = self.ctx, self.size
            if display:
                colour = [ctx.texture(size, 4, dtype="f1")]
            else:
                colour = [ctx.texture(size, 4, dtype="f4"), ctx.texture(size, 2, dtype="f4")]
            depth = ctx.depth_renderbuffer(size) if self.method == "points" else None
            self._targets[display] = ctx.framebuffer(colour, depth)
        return self._targets[display]

    @staticmethod
    def _set(prog, name: str, value) -> None:
        if name in prog:
            prog[name].value = value

    def _uniforms(self, prog, view: View, exposure: float) -> None:
        vp = view.view_projection().T.astype(np.float32)  # column-major for GL
        self._set(prog, "view_proj", tuple(vp.ravel()))
        self._set(prog, "size", self.size)
        self._set(prog, "splat_k", float(defaults.SPLAT_SCALE * view.focal_px()))
        self._set(prog, "max_half", int(defaults.MAX_SPLAT_PX))
        self._set(prog, "exposure", float(exposure))
        # mat3 uniform is column-major: columns = our rows, so ray_basis[i] is row i
        self._set(prog, "ray_basis", tuple(view.ray_basis().astype(np.float32).ravel()))
        self._set(prog, "sky_map", 0)
        self._set(prog, "eye", tuple(np.asarray(view.eye, np.float32)))
        self._set(prog, "has_normal", int(self.cloud.normal is not None))
        self._set(prog, "min_facing", float(defaults.COVER_MIN_FACING_COS))

    # --- drawing ---------------------------------------------------------------
    def draw(self, view: View, exposure: float, display: bool = True, framebuffer=None) -> None:
        """Render into `framebuffer` (default: this renderer's offscreen target).
        exposure: 1/(cd/m^2) from skypoint.render.tonemap.exposure_for_sky."""
        if tuple(view.resolution) != self.size:
            raise InputError(f"view resolution {view.resolution} differs from the renderer's {self.size}")
        fbo = framebuffer if framebuffer is not None else self._target(display)
        fbo.use()
        self._sky.use(0)
        if self.method == "compute":
            self._draw_compute(view, exposure, display, fbo)
        else:
            self._draw_points(view, exposure, display, fbo)

    def _draw_compute(self, view: View, exposure: float, display: bool, fbo) -> None:
        vp = view.view_projection()
        chunks = visible_chunks(self.cloud.chunk_bounds, vp)
        starts = self.cloud.chunk_start
        work = np.stack([starts[chunks], starts[chunks + 1] - starts[chunks]], axis=1).astype(np.uint32)
        self.points_drawn = int(work[:, 1].sum()) if len(work) else 0
        self._depth.clear(chunk=b"\xff\xff\xff\xff")  # +inf bits pattern > any depth
        self._accum.clear()
        if len(work):
            self._work.write(work.tobytes())
            self._pos.bind_to_storage_buffer(0)
            self._col.bind_to_storage_buffer(1)
            self._depth.bind_to_storage_buffer(2)
            self._accum.bind_to_storage_buffer(3)
            self._work.bind_to_storage_buffer(4)
            groups = len(work) * self._groups_per_chunk
            for name in ("depth", "colour"):
                prog = self._program(name, False)
                self._uniforms(prog, view, exposure)
                prog.run(groups)
                self.ctx.memory_barrier()
        self._depth.bind_to_storage_buffer(2)
        self._accum.bind_to_storage_buffer(3)
        prog = self._program("resolve", display)
        self._uniforms(prog, view, exposure)
        self.ctx.disable(self.ctx.DEPTH_TEST)
        self._vao(prog).render(vertices=3)

    def _vao(self, prog):
        key = ("vao", id(prog))
        if key not in self._programs:
            self._programs[key] = self.ctx.vertex_array(prog, [])
        return self._programs[key]

    def _draw_points(self, view: View, exposure: float, display: bool, fbo) -> None:
        ctx = self.ctx
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        bg = self._program("background", display)
        self._uniforms(bg, view, exposure)
        ctx.disable(ctx.DEPTH_TEST)
        self._vao(bg).render(vertices=3)
        prog = self._program("naive", display)
        self._uniforms(prog, view, exposure)
        if display not in self._point_vaos:
            self._point_vaos[display] = ctx.vertex_array(
                prog, [(self._pos, "3f u u", "in_pos", "in_axes", "in_radii"), (self._col, "2u", "in_colour")])
        ctx.enable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
        self._point_vaos[display].render(ctx.POINTS, vertices=self.cloud.n_points)
        ctx.disable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
        self.points_drawn = self.cloud.n_points

    # --- results ---------------------------------------------------------------
    def render_srgb(self, view: View, exposure: float) -> np.ndarray:
        """(h, w, 3) uint8 sRGB frame, top row first (the window's image)."""
        self.draw(view, exposure, display=True)
        w, h = self.size
        data = np.frombuffer(self._target(True).read(components=3, alignment=1), np.uint8)
        return data.reshape(h, w, 3)[::-1]

    def render(self, view: View, exposure: float) -> Frame:
        """Linear frame (cd/m^2, lux, coverage, depth), top row first. `exposure` sets
        the fixed-point range only (values above POINT_ACCUM_MAX/exposure clip)."""
        self.draw(view, exposure, display=False)
        w, h = self.size
        fbo = self._target(False)
        rgba = np.frombuffer(fbo.read(components=4, dtype="f4", attachment=0), np.float32).reshape(h, w, 4)[::-1]
        cd = np.frombuffer(fbo.read(components=2, dtype="f4", attachment=1), np.float32).reshape(h, w, 2)[::-1]
        return Frame(np.ascontiguousarray(rgba[..., :3]), np.ascontiguousarray(rgba[..., 3]),
                     np.ascontiguousarray(cd[..., 0]), np.ascontiguousarray(cd[..., 1]))

    def release(self) -> None:
        """Free the GL objects (the context itself stays)."""
        _park(self.ctx)  # never delete the bound framebuffer: moderngl would rebind its dead name
        for fbo in self._targets.values():
            for tex in fbo.color_attachments:
                tex.release()
            if fbo.depth_attachment is not None:
                fbo.depth_attachment.release()
            fbo.release()
        for obj in self._programs.values():
            obj.release()
        for buf in (self._pos, self._col, self._sky):
            buf.release()
        if self.method == "compute":
            for buf in (self._depth, self._accum, self._work):
                buf.release()
