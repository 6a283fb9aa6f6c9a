"""The point renderer (paper §4.3, playback): PointRenderer draws a PointCloud
from a View, with the sky behind it, into offscreen targets or a window.

Methods, chosen by name (resolve_method; "auto" picks one per context):
"compute" (a single-pass compute-shader rasteriser after Schuetz et al. 2021,
packed 32-bit keys, crack fill; two-pass above PACKED_MAX_SLOTS points),
"cpu" (the same keys and frames from compiled loops, skypoint.points.cpu)
and "points" (plain GL_POINTS, where compute shaders are missing).
Far chunks draw an LOD prefix of their points (points.view.lod_chunks).
See docs/playback.md for the keys, the splats, the crack fill and point LOD.
"""
from __future__ import annotations

import time

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.jit import numba
from skypoint.points.cloud import BUILD_BLOCK, PointCloud
from skypoint.points.cpu import WIDE_MAX_SLOTS, CpuRasteriser, needs_compiling, wide_to_packed
from skypoint.camera.view import View
from skypoint.points.view import lod_chunks

#: The methods a renderer runs; "auto" (resolve_method) names one of the first two.
METHODS = tuple(m for m in defaults.POINTS.methods if m != "auto")
#: The single-pass key (shaders/points_key.glsl): 12 bits of log depth over a
#: 20-bit slot, the point's rank among the points drawn this frame, which the
#: frame hands out in blocks of BLOCK_POINTS (a block: a run of one chunk's
#: points, blocks[slot >> 6]). A frame drawing more than PACKED_MAX_SLOTS
#: slots falls back to the two-pass key (over the same LOD prefixes).
PACKED_DEPTH_STEPS = 4095
BLOCK_POINTS = 64
PACKED_MAX_SLOTS = 1 << 20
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


def resolve_method(ctx, method: str) -> str:
    """The point method `method` names on context ctx: "auto" is "cpu" on
    software GL (there the compiled loops beat a compute shader on the same
    cores: docs/playback.md#cpu-rasteriser) and "compute" on a GPU; the others
    are themselves."""
    if method == "auto":
        from skypoint.gl.context import is_software

        return "cpu" if is_software(ctx) else "compute"
    if method not in METHODS:
        raise InputError(f"unknown point method '{method}'; valid: {', '.join(defaults.POINTS.methods)}")
    return method


def rgb9e5(rgb: np.ndarray) -> np.ndarray:
    """(n, 3) linear colour (cd/m^2, >= 0) -> (n,) uint32 RGB9E5 (GL's shared-
    exponent format: 9-bit mantissas, exponent biased by 15; values clip at
    65408). The largest channel keeps 9 significant bits (relative error
    <= 2^-9), the others the same absolute step."""
    c = np.clip(np.nan_to_num(np.asarray(rgb, np.float64)), 0.0, 511.0 / 512.0 * 2.0**16)
    top = c.max(axis=1)
    exp = np.maximum(np.floor(np.log2(np.maximum(top, 2.0**-16))), -16.0) + 16.0  # biased by 15, +1
    step = np.exp2(exp - 24.0)
    bump = np.floor(top / step + 0.5) >= 512.0  # rounding reached 2^9: one exponent up
    exp, step = exp + bump, step * np.where(bump, 2.0, 1.0)
    m = np.minimum(np.floor(c / step[:, None] + 0.5), 511.0).astype(np.uint32)
    return m[:, 0] | (m[:, 1] << 9) | (m[:, 2] << 18) | (exp.astype(np.uint32) << 27)


#: GL's cube map faces (+x, -x, +y, -y, +z, -z): the direction of face
#: coordinates (sc, tc) in [-1, 1] is major * axis + sc * s_axis + tc * t_axis
#: (OpenGL 4.5 table 8.19, with s, t = (sc, tc + 1) / 2).
_CUBE_FACES = (((1, 0, 0), (0, 0, -1), (0, -1, 0)), ((-1, 0, 0), (0, 0, 1), (0, -1, 0)),
               ((0, 1, 0), (1, 0, 0), (0, 0, 1)), ((0, -1, 0), (1, 0, 0), (0, 0, -1)),
               ((0, 0, 1), (1, 0, 0), (0, -1, 0)), ((0, 0, -1), (-1, 0, 0), (0, -1, 0)))


def sky_cube(table: np.ndarray) -> np.ndarray:
    """(6, f, f, 3) float32 cube map faces (GL order, row 0 at t = 0) of the
    lat-long sky map `table` (hs, ws, 3) (points.sky.sky_map; the horizon
    between its rows hs/2 - 1 and hs/2), f = ws / 4 (>= 4), which keeps the
    map's texel angle (0.35 degrees for the 1024-wide default). Bilinear as
    points.sky.sample_sky_map, but a texel above the horizon reads only rows
    above it and one below only rows below: resampling would otherwise blur
    the horizon's step (to the ground's black under CIE skies) over twice
    the map's texel, a visible band at 512 px."""
    h, w = table.shape[:2]
    f = max(w // 4, 4)
    c = (np.arange(f) + 0.5) / f * 2.0 - 1.0
    tc, sc = np.meshgrid(c, c, indexing="ij")
    faces = []
    for major, s_axis, t_axis in _CUBE_FACES:
        d = np.asarray(major, float) + sc[..., None] * np.asarray(s_axis, float) + tc[..., None] * np.asarray(t_axis, float)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        u = np.mod(np.arctan2(d[..., 0], d[..., 1]), 2 * np.pi) / (2 * np.pi) * w - 0.5
        v = np.arccos(np.clip(d[..., 2], -1, 1)) / np.pi * h - 0.5
        up = d[..., 2] >= 0.0
        v = np.where(up, np.clip(v, 0, max(h // 2 - 1, 0)), np.clip(v, min(h // 2, h - 1), h - 1))
        u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
        v1 = np.where(up, np.minimum(v0 + 1, max(h // 2 - 1, 0)), np.minimum(v0 + 1, h - 1))
        fu, fv = (u - u0)[..., None], (v - v0)[..., None]
        a, b = u0 % w, (u0 + 1) % w
        faces.append((table[v0, a] * (1 - fu) + table[v0, b] * fu) * (1 - fv)
                     + (table[v1, a] * (1 - fu) + table[v1, b] * fu) * fv)
    return np.ascontiguousarray(np.stack(faces), np.float32)


def pack_points(cloud: PointCloud) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GPU layout, three arrays: (n, 4) uint32 [x, y, z float bits (m), RGB9E5
    colour (cd/m^2)] read by every pass; (n, 4) uint32 surfels
    (shaders/points_surfel.glsl): the semi-axis vectors U = ru u, V = rv (n x u)
    (m) as six half floats [U.xy, U.z | V.x, V.yz, 0] (without normals word 0
    holds half-float sqrt(footprint), a facing square); (n,) float32 lux, read
    only for linear frames. Packed BUILD_BLOCK points at a time, so the
    float64 work stays a few tens of MB."""
    n = cloud.n_points
    pts = np.zeros((n, 4), np.uint32)
    pts[:, :3] = cloud.position.astype(np.float32).view(np.uint32)
    surf = np.zeros((n, 4), np.uint32)
    for a in range(0, n, BUILD_BLOCK):
        b = min(a + BUILD_BLOCK, n)
        pts[a:b, 3] = rgb9e5(cloud.rgb[a:b])
        half = np.zeros((b - a, 6), np.float16)
        if cloud.normal is not None:
            u = np.asarray(cloud.axis_u[a:b], np.float64)
            v = np.cross(np.asarray(cloud.normal[a:b], np.float64), u)
            r = np.minimum(np.asarray(cloud.radii[a:b], np.float64), 65000.0)
            half[:, :3] = u * r[:, :1]
            half[:, 3:] = v * r[:, 1:]
        else:
            half[:, 0] = np.sqrt(np.maximum(cloud.footprint[a:b], 0.0))
        surf[a:b, :3] = half.view(np.uint32).reshape(b - a, 3)
    lux = np.zeros(n, np.float32) if cloud.lux is None else np.asarray(cloud.lux, np.float32)
    return pts, surf, lux


def growth_bits(count: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    """(c,) uint32: each chunk's surfel growth sqrt(count / drawn), which keeps
    the drawn prefix's surfels the chunk's area, as a half float shifted to
    the high 16 bits (the shaders' unpackHalf2x16(word).y), for a work word
    count | growth."""
    grow = np.sqrt(np.asarray(count, np.float64) / np.maximum(np.asarray(drawn, np.int64), 1)).astype(np.float16)
    return grow.view(np.uint16).astype(np.uint32) << 16


def frame_blocks(first: np.ndarray, count: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    """The single pass's work: (b, 2) uint32 blocks [first point, points |
    half-float surfel growth << 16] of <= BLOCK_POINTS points each, covering
    the first drawn[c] of the count[c] points from first[c] of each chunk c
    (the prefix LOD keeps); the growth sqrt(count / drawn) keeps the drawn
    surfels' area the chunk's. Padded with empty blocks to whole workgroups
    (LOCAL * PER_THREAD slots); slot s is point blocks[s >> 6].x + (s & 63)."""
    drawn = np.asarray(drawn, np.int64)
    total = int((-(-drawn // BLOCK_POINTS)).sum())
    per_group = LOCAL * PER_THREAD // BLOCK_POINTS
    out = np.zeros((-(-total // per_group) * per_group, 2), np.uint32)
    if total:
        _blocks_loop(np.asarray(first, np.int64), drawn, growth_bits(count, drawn), BLOCK_POINTS, out)
    return out


@numba.njit(cache=True)
def _blocks_loop(first, drawn, grow, block, out):
    """frame_blocks' rows, chunk by chunk (a compiled loop: numpy's repeat and
    cumsum cost more per frame)."""
    b = 0
    for c in range(len(drawn)):
        for offset in range(0, drawn[c], block):
            out[b, 0] = first[c] + offset
            out[b, 1] = np.uint32(min(drawn[c] - offset, block)) | grow[c]
            b += 1


_PARKING: dict[int, object] = {}


def park_framebuffer(ctx) -> None:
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
    sky_table: (hs, ws, 3) float32 lat-long sky map (points.sky.sky_map).
    method: "auto", "compute", "cpu" or "points" (resolve_method).
    """

    def __init__(self, ctx, cloud: PointCloud, resolution: tuple[int, int], sky_table: np.ndarray,
                 method: str = "auto"):
        method = resolve_method(ctx, method)
        self.ctx, self.cloud, self.method = ctx, cloud, method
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
        pts, surf, lux = pack_points(cloud)
        # at least 16 bytes: GL buffers may not be empty
        # from the arrays' memory (a bytes copy of each would double the peak)
        self._pts = ctx.buffer(pts if len(pts) else bytes(16))
        self._surf = ctx.buffer(surf if len(surf) else bytes(16))
        self._lux = ctx.buffer(lux if len(lux) else bytes(16))
        cube = sky_cube(sky_table)
        #: the cpu method's last display frame, else None: (h, w, 4) bottom row
        #: first, or render_srgb's (h, w, 3) top row first; and whether it waits
        #: to go up into the display target (display_target)
        self._cpu_image: np.ndarray | None = None
        self._cpu_pending = False
        self._sky = ctx.texture_cube(cube.shape[1:3][::-1], 3, cube.tobytes(), dtype="f4")
        self._programs: dict[tuple[str, bool], object] = {}
        self._uniform_view: View | None = None  # the view (and exposure) _uniform_values are for
        self._uniform_exposure: float | None = None
        self._uniform_values: dict[str, object] = {}
        self._targets: dict[bool, object] = {}
        #: points drawn per pixel a far chunk can cover (point LOD,
        #: points.view.lod_chunks); None draws every point of the visible chunks
        self.lod: float | None = LOD_POINTS_PER_PIXEL
        self._chunk_counts = cloud.chunk_counts
        self._chunk_area, self._chunk_axis_area = cloud.chunk_area()
        self._cpu = CpuRasteriser(pts, surf, cloud.normal is not None, self.size, cube) if method == "cpu" else None
        #: the first frame compiles the cpu method's loops (points.cpu.needs_compiling)
        self.compiles_first_frame = method == "cpu" and needs_compiling()
        if method != "points":
            w, h = self.size
            # per pixel: ~key, RGB9E5 colour, then (linear frames only) lux, depth
            self._pixels = [ctx.buffer(reserve=4 * w * h) for _ in range(4)]
            self._groups_per_chunk = -(-int(self._chunk_counts.max(initial=1)) // (LOCAL * PER_THREAD))
            # the frame's blocks (single pass) or visible chunks (two-pass),
            # grown as needed; (0, 0) entries pad the blocks to whole workgroups
            self._work = ctx.buffer(reserve=8 * max(cloud.n_chunks, 1024))
            # the large-point list: indirect dispatch size (3), count, slots (the
            # compute single pass's; the cpu method draws its large points itself)
            slots = min(cloud.n_points, PACKED_MAX_SLOTS) if method == "compute" else 0
            self._large = ctx.buffer(reserve=16 + 4 * slots + 4)
            # the resolve's crack candidates for its fill pass: dispatch size, count, pixels;
            # the key each filled candidate takes for the second fill (by list index)
            self._cracks = ctx.buffer(reserve=16 + 4 * w * h)
            self._fill_keys = ctx.buffer(reserve=4 * w * h)
        else:
            self._point_vaos: dict[bool, object] = {}

    # --- programs and targets ------------------------------------------------
    def _defines(self, display: bool) -> dict[str, object]:
        d: dict[str, object] = {"LOCAL": LOCAL, "PER_THREAD": PER_THREAD,
                                "GROUPS_PER_CHUNK": self._groups_per_chunk if self.method != "points" else 1,
                                "DEPTH_TOL": f"{defaults.POINTS.depth_tolerance:.6f}",
                                "DEPTH_MANTISSA": defaults.POINTS.depth_key_mantissa_bits,
                                "FAST_PX": f"{defaults.POINTS.fast_splat_px:.6f}",
                                "FILL_MIN": defaults.POINTS.hole_fill_neighbours,
                                "MEDIUM_PX": f"{MEDIUM_PX:.6f}",
                                "DIST_BIAS": f"{defaults.POINTS.key_dist_bias:.6f}"}
        d["DISPLAY" if display else "LINEAR"] = 1
        return d

    def _program(self, name: str, display: bool):
        key = (name, display)
        if key not in self._programs:
            from skypoint.gl.programs import load_compute, load_program

            if name.startswith("cracks"):  # the resolve's fill pass (points_resolve.glsl's stages)
                stage = {"cracks": {}, "cracks_packed": {"PACKED": 1, "FILL_STAGE": 1},
                         "cracks_commit": {"PACKED": 1, "FILL_STAGE": 2},
                         "cracks_again": {"PACKED": 1, "FILL_STAGE": 3}}[name]
                self._programs[key] = load_compute(self.ctx, "points_resolve.glsl",
                                                   {**self._defines(display), **stage})
            elif name in ("depth", "colour", "fast", "large"):
                # only the colour pass differs between the outputs
                self._programs[key] = load_compute(self.ctx, f"points_{name}.glsl",
                                                   self._defines(display and name == "colour"))
            elif name == "resolve_packed":
                self._programs[key] = load_program(self.ctx, "points_resolve.glsl",
                                                   {**self._defines(display), "PACKED": 1})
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
                "eye": tuple(np.asarray(view.eye, np.float32)), "has_normal": int(self.cloud.normal is not None),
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
        if self.method != "points":
            # always into the offscreen target: the resolve's fill pass stores
            # into its textures as images, which a window's framebuffer has not
            target = self._target(display)
            target.use()
            self._draw_compute(view, exposure, display, top_rgb)
            if framebuffer is not None:
                self.ctx.copy_framebuffer(framebuffer, self.display_target() if display else target)
                framebuffer.use()
        else:
            fbo = framebuffer if framebuffer is not None else self._target(display)
            fbo.use()
            self._draw_points(view, exposure, display, fbo)

    def _lap(self, stage: str, t0: float) -> float:
        """Profiling: wait for the GPU, add the time since t0 to stage_ms[stage]."""
        if not self.profile:
            return t0
        self.ctx.finish()
        t = time.perf_counter()
        self.stage_ms[stage] = self.stage_ms.get(stage, 0.0) + 1e3 * (t - t0)
        return t

    def _draw_compute(self, view: View, exposure: float, display: bool, top_rgb: bool) -> None:
        t = self._lap("before", time.perf_counter())
        self._cpu_image, self._cpu_pending = None, False
        starts = self.cloud.chunk_start
        chunks, drawn = lod_chunks(self.cloud.chunk_bounds, self._chunk_counts, self._chunk_area,
                                   self._chunk_axis_area, view, self.lod, BLOCK_POINTS)
        blocks = frame_blocks(starts[chunks], self._chunk_counts[chunks], drawn)
        # the cpu method's display frames keep 32-bit slots (points.cpu's wide keys)
        limit = WIDE_MAX_SLOTS if self._cpu is not None and display else PACKED_MAX_SLOTS
        if len(blocks) * BLOCK_POINTS <= limit:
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

    def _draw_packed(self, view: View, exposure: float, display: bool, blocks: np.ndarray, t: float,
                     top_rgb: bool) -> None:
        """The single pass (shaders/points_fast.glsl, points_large.glsl) and the
        packed resolve; blocks: (b, 2) uint32 from frame_blocks, b a whole
        number of workgroups' worth, b * BLOCK_POINTS <= PACKED_MAX_SLOTS (the
        cpu method's display frames: <= WIDE_MAX_SLOTS)."""
        keys = self._pixels[0]
        if self._cpu is not None:  # the cpu method: the single pass here
            t = self._lap("cull_clear", t)
            uniforms = self._uniform_dict(view, exposure)
            cpu_keys = self._cpu.keys(blocks, uniforms, defaults.POINTS.fast_splat_px, MEDIUM_PX,
                                      defaults.POINTS.key_dist_bias)
            t = self._lap("cpu_splat", t)
            if display:  # and the resolve; the frame goes up as a texture when shown (display_target)
                image = self._cpu.display(cpu_keys, blocks, exposure, view.ray_basis(), uniforms["depth_scale"],
                                          defaults.POINTS.hole_fill_neighbours, defaults.POINTS.depth_tolerance,
                                          top_rgb)
                self._lap("cpu_resolve", t)
                self._cpu_image, self._cpu_pending = image, True
                return
            keys.write(wide_to_packed(cpu_keys))  # linear frames: the GL resolve
        else:
            keys.clear()
            t = self._lap("cull_clear", t)
        keys.bind_to_storage_buffer(2)
        if len(blocks):
            self._write_work(blocks)  # before binding: bind ranges are the size at bind time
        self._pts.bind_to_storage_buffer(0)
        self._surf.bind_to_storage_buffer(1)
        self._work.bind_to_storage_buffer(4)
        self._lux.bind_to_storage_buffer(5)
        if len(blocks) and self._cpu is None:
            self._large.write(np.array([0, 1, 1, 0], np.uint32).tobytes())
            self._large.bind_to_storage_buffer(8)
            prog = self._program("fast", False)
            self._uniforms(prog, view, exposure)
            prog.run(len(blocks) * BLOCK_POINTS // (LOCAL * PER_THREAD))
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
            layout = [(self._pts, "3f u", "in_pos", "in_rgb"), (self._surf, "4u", "in_surfel")]
            if not display:
                layout.append((self._lux, "f", "in_lux"))
            self._point_vaos[display] = ctx.vertex_array(prog, layout)
        ctx.enable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
        self._point_vaos[display].render(ctx.POINTS, vertices=self.cloud.n_points)
        ctx.disable(ctx.DEPTH_TEST | ctx.PROGRAM_POINT_SIZE)
        self.points_drawn = self.cloud.n_points

    # --- results ---------------------------------------------------------------
    def display_target(self):
        """The framebuffer holding the last display frame: the cpu method's
        frame goes up into its texture here, when first asked for (a window
        shows it; render_srgb and export read the frame itself, so theirs
        never goes up)."""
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
        if self._cpu_image is not None:  # the cpu method's frame, resolved top row first
            return self._cpu_image
        w, h = self.size
        data = np.frombuffer(self._target(True).read(components=3, alignment=1), np.uint8)
        return np.ascontiguousarray(data.reshape(h, w, 3)[::-1])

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
        if self.method != "points":
            for buf in self._pixels + [self._work, self._large, self._cracks, self._fill_keys]:
                buf.release()
