"""What every point renderer shares (PointRenderer): the packed points and
the sky in GL buffers, the frame's uniforms, offscreen targets, programs by
name (each class's PROGRAMS), reading frames back and releasing. The
renderers' tunables live here, read per frame or per program, so a bench
may set them by name (bench/playback_ab.py).
"""
from __future__ import annotations

import time
from collections import namedtuple

import numpy as np

from skypoint import defaults
from skypoint.camera.view import View
from skypoint.errors import InputError
from skypoint.gl.context import park_framebuffer
from skypoint.gl.programs import load_compute, load_program
from skypoint.points.cloud import PointCloud
from skypoint.points.pack import PACKED_DEPTH_STEPS, pack_points, sky_cube
from skypoint.points.pool import PointPool

#: Splats whose screen box reaches at most this far (px) from the centre are
#: drawn in the hot pass over their box of at most 4x4 pixels (points_fast.glsl): 1.5 px is
#: the most a 4-pixel-centre row can hold.
MEDIUM_PX = 1.5
#: Workgroup size and points per thread of the compute passes.
LOCAL = 128
PER_THREAD = 8
#: Point LOD (points.view.lod_chunks): a far chunk draws this many points per
#: pixel its surface can cover, its surfels grown by sqrt(count / drawn).
LOD_POINTS_PER_PIXEL = defaults.POINTS.lod_points_per_pixel

#: A program of a renderer's PROGRAMS: a compute shader or a draw program
#: (vertex and fragment), its shader file, the defines it adds, and whether
#: it differs between display and linear output (else the linear one's).
ProgramSpec = namedtuple("ProgramSpec", ("compute", "shader", "defines", "per_output"))


def group_slots() -> int:
    """Slots (points) of one compute workgroup: LOCAL * PER_THREAD."""
    return LOCAL * PER_THREAD


class Frame:
    """One rendered frame, top row first.

    linear: (h, w, 3) float32 cd/m^2; lux: (h, w) float32 (0 where sky);
    coverage: (h, w) float32, 1 a point, 0.5 a filled crack, 0 sky;
    depth: (h, w) float32 view depth (m) of the nearest point, 0 where sky."""

    def __init__(self, linear: np.ndarray, lux: np.ndarray, coverage: np.ndarray, depth: np.ndarray):
        self.linear, self.lux, self.coverage, self.depth = linear, lux, coverage, depth


class PointRenderer:
    """Draws one PointCloud at a fixed resolution (w, h) into offscreen targets
    or into the bound framebuffer (play's window); one subclass per point
    method (make_point_renderer picks it by name).

    ctx: a moderngl context (skypoint.gl.context.shared_context() headless).
    sky_table: (hs, ws, 3) float32 lat-long sky map (points.sky.sky_map).
    """

    #: the point method's name (skypoint.gl.point_renderers.METHODS)
    method = ""
    #: the programs the method draws with, by name (_program)
    PROGRAMS: dict[str, ProgramSpec] = {}
    #: whether its targets have a depth buffer (GL's depth test)
    depth_buffer = False

    def __init__(self, ctx, cloud: PointCloud | PointPool, resolution: tuple[int, int], sky_table: np.ndarray):
        self.ctx, self.cloud = ctx, cloud
        self.size = (int(resolution[0]), int(resolution[1]))
        self.points_drawn = 0
        #: the largest reach (px) a splat is drawn with: the cloud's own (its
        #: database's --max-splat-px) on the path; play raises it to
        #: defaults.POINTS.max_splat_px in free flight, where the camera may come nearer than
        #: any frame that acquired the points and a small reach leaves holes
        self.max_splat_px = int(cloud.max_splat_px)
        #: set True to have each compute draw wait for the GPU after every stage
        #: and add its milliseconds to stage_ms (read by bench/playback.py)
        self.profile = False
        self.stage_ms: dict[str, float] = {}
        #: the first frame compiles the cpu method's loops (points.cpu.needs_compiling)
        self.compiles_first_frame = False
        #: a pool (PointPool): chunks come and go (write_points, set_chunks)
        self.pooled = isinstance(cloud, PointPool)
        self.has_normal = cloud.has_normal if self.pooled else cloud.normal is not None
        if self.pooled:
            pts = surf = None
            cap = max(int(cloud.capacity), 1)
            self._pts, self._surf, self._lux = (ctx.buffer(reserve=k * cap) for k in (16, 16, 4))
        else:
            pts, surf, lux = pack_points(cloud)
            # at least 16 bytes: GL buffers may not be empty
            # from the arrays' memory (a bytes copy of each would double the peak)
            self._pts = ctx.buffer(pts if len(pts) else bytes(16))
            self._surf = ctx.buffer(surf if len(surf) else bytes(16))
            self._lux = ctx.buffer(lux if len(lux) else bytes(16))
        cube = sky_cube(sky_table)
        self._sky = ctx.texture_cube(cube.shape[1:3][::-1], 3, cube.tobytes(), dtype="f4")
        self._programs: dict[tuple[str, bool], object] = {}
        self._uniform_view: View | None = None  # the view (and exposure) _uniform_values are for
        self._uniform_exposure: float | None = None
        self._uniform_values: dict[str, object] = {}
        self._targets: dict[bool, object] = {}
        #: points drawn per pixel a far chunk can cover (point LOD,
        #: points.view.lod_chunks); None draws every point of the visible chunks
        self.lod: float | None = LOD_POINTS_PER_PIXEL
        if self.pooled:
            self.set_chunks(np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64),
                            np.zeros((0, 2, 3), np.float32), np.zeros(0), np.zeros((0, 3)))
        else:
            self._chunk_start, self._chunk_bounds = cloud.chunk_start, cloud.chunk_bounds
            self._chunk_counts = cloud.chunk_counts
            self._chunk_resident: np.ndarray | None = None
            self._chunk_area, self._chunk_axis_area = cloud.chunk_area()
        self._groups_per_chunk = 1
        self._allocate(pts, surf, cube)

    def set_sky(self, sky_table: np.ndarray) -> None:
        """Draw a new sky behind the points (points.sky.sky_map, the same size
        as the one the renderer was made with): play's time of day."""
        cube = sky_cube(sky_table)
        for face in range(6):
            self._sky.write(face, np.ascontiguousarray(cube[face]).tobytes())
        cpu = getattr(self, "_cpu", None)
        if cpu is not None:  # the cpu method samples its own copy of the faces
            cpu.cube = cube

    #: bytes of host and GL memory one point slot of a pool takes (the
    #: streamer's budget divides by it): the three GL buffers
    bytes_per_point = 36

    def set_chunks(self, start: np.ndarray, counts: np.ndarray, resident: np.ndarray, bounds: np.ndarray,
                   area: np.ndarray, axis_area: np.ndarray) -> None:
        """A pool's chunks to draw from now on (c of them): start (c + 1,)
        int64 whose first c entries are each chunk's first slot, counts (c,)
        its points in the database (the LOD's and the surfels' growth's
        count), resident (c,) the prefix of them in the slots (a frame draws
        at most these), bounds (c, 2, 3), area (c,) and axis_area (c, 3) as
        PointCloud.chunk_area."""
        self._chunk_start = np.asarray(start, np.int64)
        self._chunk_counts = np.asarray(counts, np.int64)
        self._chunk_resident = np.asarray(resident, np.int64)
        self._chunk_bounds = np.asarray(bounds, np.float32)
        self._chunk_area, self._chunk_axis_area = np.asarray(area, np.float64), np.asarray(axis_area, np.float64)

    def write_points(self, first: int, pts: np.ndarray, surf: np.ndarray, lux: np.ndarray) -> None:
        """Put packed points (pack_points' three arrays) into a pool's slots
        first .. first + len(pts)."""
        if not self.pooled:
            raise ValueError("write_points needs a renderer made on a PointPool")
        self._pts.write(np.ascontiguousarray(pts, np.uint32), offset=16 * first)
        self._surf.write(np.ascontiguousarray(surf, np.uint32), offset=16 * first)
        self._lux.write(np.ascontiguousarray(lux, np.float32), offset=4 * first)

    def move_points(self, src: int, dst: int, n: int) -> None:
        """Move a pool's slots src .. src + n down to dst (< src; the
        streamer compacting its pool), in steps that never overlap."""
        step = src - dst
        for buf, size in ((self._pts, 16), (self._surf, 16), (self._lux, 4)):
            for a in range(0, n, step):
                m = min(step, n - a)
                self.ctx.copy_buffer(buf, buf, m * size, read_offset=(src + a) * size, write_offset=(dst + a) * size)

    def _allocate(self, pts: np.ndarray | None, surf: np.ndarray | None, cube: np.ndarray) -> None:
        """The method's own buffers, from the packed points (pack_points; None
        for a pool, filled later by write_points) and the sky's cube faces
        (sky_cube)."""

    # --- programs and targets ------------------------------------------------
    def _defines(self, display: bool) -> dict[str, object]:
        d: dict[str, object] = {"LOCAL": LOCAL, "PER_THREAD": PER_THREAD,
                                "GROUPS_PER_CHUNK": self._groups_per_chunk,
                                "DEPTH_TOL": f"{defaults.POINTS.depth_tolerance:.6f}",
                                "DEPTH_MANTISSA": defaults.POINTS.depth_key_mantissa_bits,
                                "FAST_PX": f"{defaults.POINTS.fast_splat_px:.6f}",
                                "FILL_MIN": defaults.POINTS.hole_fill_neighbours,
                                "MEDIUM_PX": f"{MEDIUM_PX:.6f}",
                                "DIST_BIAS": f"{defaults.POINTS.key_dist_bias:.6f}"}
        d["DISPLAY" if display else "LINEAR"] = 1
        return d

    def _program(self, name: str, display: bool):
        """The program PROGRAMS[name] for display (else linear) output, compiled once."""
        key = (name, display)
        if key not in self._programs:
            spec = self.PROGRAMS[name]
            defines = {**self._defines(display and spec.per_output), **spec.defines}
            load = load_compute if spec.compute else load_program
            self._programs[key] = load(self.ctx, spec.shader, defines)
        return self._programs[key]

    def _target(self, display: bool):
        """Offscreen framebuffer: rgba8 (display) or rgba32f + r32f coverage (linear)."""
        if display not in self._targets:
            ctx, size = self.ctx, self.size
            if display:
                colour = [ctx.texture(size, 4, dtype="f1")]
            else:
                colour = [ctx.texture(size, 4, dtype="f4"), ctx.texture(size, 2, dtype="f4")]
            depth = ctx.depth_renderbuffer(size) if self.depth_buffer else None
            self._targets[display] = ctx.framebuffer(colour, depth)
        return self._targets[display]

    @staticmethod
    def _set(prog, name: str, value) -> None:
        if name in prog:
            prog[name].value = value

    def _uniform_dict(self, view: View, exposure: float) -> dict[str, object]:
        """The frame's uniform values (computed once per view and exposure: a
        frame sets them on several programs, and the cpu method reads them)."""
        # by identity: a View is frozen, and the reference held keeps its id unique
        if (self._uniform_view is not view or self._uniform_exposure != exposure
                or self._uniform_values.get("max_half") != self.max_splat_px):
            vp = view.view_projection().T.astype(np.float32)  # column-major for GL
            # packed keys (points_key.glsl): log2 depth from near (0) to far (4094)
            scale = (PACKED_DEPTH_STEPS - 1) / np.log2(view.far / view.near)
            self._uniform_values = {
                "view_proj": tuple(vp.ravel()), "size": self.size,
                "splat_k": float(defaults.POINTS.splat_scale * view.focal_px()), "focal": float(view.focal_px()),
                "max_half": int(self.max_splat_px), "exposure": float(exposure),
                # mat3 uniform is column-major: columns = our rows, so ray_basis[i] is row i
                "ray_basis": tuple(view.ray_basis().astype(np.float32).ravel()), "sky_cube": 0,
                "eye": tuple(np.asarray(view.eye, np.float32)), "has_normal": int(self.has_normal),
                "min_facing": float(defaults.ACQUIRE.cover_min_facing_cos), "depth_scale": float(scale),
                "depth_offset": float(-np.log2(view.near) * scale),
                # not uniforms: the cpu method's float64 projection and eye (far from
                # the origin the float32 matrix's translation is centimetres off)
                "view_proj_f64": view.view_projection(), "eye_f64": np.asarray(view.eye, np.float64)}
            self._uniform_view, self._uniform_exposure = view, exposure
        return self._uniform_values

    def _uniforms(self, prog, view: View, exposure: float) -> None:
        """Set the frame's uniforms that `prog` has."""
        for name, value in self._uniform_dict(view, exposure).items():
            self._set(prog, name, value)

    def _vao(self, prog):
        key = ("vao", id(prog))
        if key not in self._programs:
            self._programs[key] = self.ctx.vertex_array(prog, [])
        return self._programs[key]

    # --- drawing ---------------------------------------------------------------
    def draw(self, view: View, exposure: float, display: bool = True, framebuffer=None) -> None:
        """Render into `framebuffer` (default: this renderer's offscreen target).
        exposure: 1/(cd/m^2) from skypoint.points.tonemap.exposure_for_sky."""
        self._draw(view, exposure, display, framebuffer, False)

    def _draw(self, view: View, exposure: float, display: bool, framebuffer, top_rgb: bool) -> None:
        """draw; top_rgb: the frame is for reading back (render_srgb), so the
        cpu method resolves it top row first, as it is returned."""
        if tuple(view.resolution) != self.size:
            raise InputError(f"view resolution {view.resolution} differs from the renderer's {self.size}")
        self._sky.use(0)
        self._draw_frame(view, exposure, display, framebuffer, top_rgb)

    def _draw_frame(self, view: View, exposure: float, display: bool, framebuffer, top_rgb: bool) -> None:
        """The method's frame, as _draw's arguments (the sky bound to unit 0)."""
        raise NotImplementedError

    def _lap(self, stage: str, t0: float) -> float:
        """Profiling: wait for the GPU, add the time since t0 to stage_ms[stage]."""
        if not self.profile:
            return t0
        self.ctx.finish()
        t = time.perf_counter()
        self.stage_ms[stage] = self.stage_ms.get(stage, 0.0) + 1e3 * (t - t0)
        return t

    # --- results ---------------------------------------------------------------
    def display_target(self):
        """The framebuffer holding the last display frame."""
        return self._target(True)

    def _read_srgb(self) -> np.ndarray:
        """The display target's (h, w, 3) uint8 frame, top row first."""
        w, h = self.size
        data = np.frombuffer(self._target(True).read(components=3, alignment=1), np.uint8)
        return np.ascontiguousarray(data.reshape(h, w, 3)[::-1])

    def at_frame(self, k: int | None) -> None:
        """The path frame the next draw is (None: off the path); a whole
        cloud needs not know (the streamed renderer does)."""

    def render_srgb(self, view: View, exposure: float) -> np.ndarray:
        """(h, w, 3) uint8 sRGB frame, top row first (the window's image)."""
        self._draw(view, exposure, True, None, True)
        return self._read_srgb()

    def render(self, view: View, exposure: float) -> Frame:
        """Linear frame (cd/m^2, lux, coverage, depth), top row first. `exposure`
        only matters to the GL_POINTS method's float targets (none clips)."""
        self.draw(view, exposure, display=False)
        w, h = self.size
        fbo = self._target(False)
        rgba = np.frombuffer(fbo.read(components=4, dtype="f4", attachment=0), np.float32).reshape(h, w, 4)[::-1]
        cd = np.frombuffer(fbo.read(components=2, dtype="f4", attachment=1), np.float32).reshape(h, w, 2)[::-1]
        return Frame(np.ascontiguousarray(rgba[..., :3]), np.ascontiguousarray(rgba[..., 3]),
                     np.ascontiguousarray(cd[..., 0]), np.ascontiguousarray(cd[..., 1]))

    def release(self) -> None:
        """Free the GL objects (the context itself stays)."""
        park_framebuffer(self.ctx)  # never delete the bound framebuffer: moderngl would rebind its dead name
        for fbo in self._targets.values():
            for tex in fbo.color_attachments:
                tex.release()
            if fbo.depth_attachment is not None:
                fbo.depth_attachment.release()
            fbo.release()
        for obj in self._programs.values():
            obj.release()
        for buf in (self._pts, self._surf, self._lux, self._sky):
            buf.release()
