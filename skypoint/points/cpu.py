"""The point rasteriser's "cpu" method (paper §4.3 playback): the single pass
(the packed keys of shaders/points_fast.glsl and points_large.glsl;
cpu_splat, cpu_draw, cpu_keys) and, for display frames, the resolve with
its double crack fill (points_resolve.glsl; cpu_resolve, cpu_colour), as
compiled loops (skypoint.gl.point_renderers.cpu draws with them). The keys
equal shaders/points_key.glsl's where the float arithmetic agrees; display
frames equal the GL resolve's to one 8-bit level (tests/gl/test_points_render.py).
Why compiled loops beat llvmpipe's compute shader: docs/playback.md#cpu-rasteriser.
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba
from skypoint.points.cloud import BUILD_BLOCK
from skypoint.points.cpu_colour import srgb_colours
from skypoint.points.cpu_draw import LANES, FrameScalars, FrameView
from skypoint.points.cpu_resolve import ENTRY_LOOPS as RESOLVE_LOOPS
from skypoint.points.cpu_resolve import PointColours, crack_fill, resolve_srgb
from skypoint.points.cpu_splat import splat


class CpuRasteriser:
    """The cpu method's frames for one PointCloud's points as the renderers
    pack them (pack_points: the same half-float surfels and RGB9E5
    colours): their wide keys, and the display frame of those keys.
    cube: the sky's (6, f, f, 3) float32 faces (sky_cube)."""

    def __init__(self, pts: np.ndarray, surf: np.ndarray, has_normal: bool, size: tuple[int, int],
                 cube: np.ndarray, capacity: int | None = None):
        # (9, n) or (4, n) float32: x, y, z, then U, V or the square's half side
        # (filled in blocks: no whole-array temporaries beside it)
        n, extra = max(len(pts), capacity or 0), 6 if has_normal else 1
        self.soa = np.empty((3 + extra, n), np.float32)
        self.colour = np.empty(n, np.uint32)
        self.has_normal = has_normal
        self.write(0, pts, surf)
        self.size = size
        self.cube = cube
        threads = numba.get_num_threads()
        # each thread's frame of keys, then LANES - 1 slack entries (draw_large's rows)
        self._keys = np.zeros((threads, size[0] * size[1] + LANES - 1), np.uint64)
        self._out = np.zeros(size[0] * size[1], np.uint64)
        self._srgb = np.zeros(n, np.uint32)  # srgb_colours at exposure:
        self._srgb_exposure: float | None = None

    @classmethod
    def empty(cls, capacity: int, has_normal: bool, size: tuple[int, int], cube: np.ndarray) -> "CpuRasteriser":
        """A rasteriser with room for `capacity` points, filled later by write
        (a renderer's PointPool); memory not written stays untouched."""
        return cls(np.zeros((0, 4), np.uint32), np.zeros((0, 4), np.uint32), has_normal, size, cube,
                   capacity=capacity)

    def write(self, first: int, pts: np.ndarray, surf: np.ndarray) -> None:
        """Points pts, surf (pack_points' layout) into slots first .. first + len(pts)
        (filled in blocks: no whole-array temporaries beside them)."""
        extra = self.soa.shape[0] - 3
        for a in range(0, len(pts), BUILD_BLOCK):
            b = min(a + BUILD_BLOCK, len(pts))
            self.soa[:3, first + a:first + b] = pts[a:b, :3].view(np.float32).T
            halves = np.ascontiguousarray(surf[a:b, :3]).view(np.float16)
            self.soa[3:, first + a:first + b] = halves[:, :extra].T
            self.colour[first + a:first + b] = pts[a:b, 3]
        if getattr(self, "_srgb_exposure", None) is not None and len(pts):
            srgb_colours(self.colour[first:first + len(pts)], float(self._srgb_exposure),
                         self._srgb[first:first + len(pts)])

    def move(self, src: int, dst: int, n: int) -> None:
        """Slots src .. src + n to dst (numpy copies overlapping slices safely)."""
        for arr in (self.soa[:, :], self.colour[None], self._srgb[None]):
            arr[:, dst:dst + n] = arr[:, src:src + n]

    def display(self, keys: np.ndarray, blocks: np.ndarray, exposure: float, ray_basis: np.ndarray,
                depth_scale: float, fill_min: int, depth_tol: float, top_rgb: bool = False) -> np.ndarray:
        """resolve_srgb's frame of the keys (which it overwrites; depth_tol
        relative, as the shader's DEPTH_TOL), the points' sRGB colours
        recomputed only when the exposure changes."""
        if self._srgb_exposure != exposure:
            srgb_colours(self.colour, float(exposure), self._srgb)
            self._srgb_exposure = exposure
        points = PointColours(blocks, self.colour, self._srgb)
        return resolve_srgb(keys, points, exposure, self.cube, ray_basis, self.size,
                            crack_fill(fill_min, depth_tol, depth_scale), top_rgb)

    def keys(self, blocks: np.ndarray, uniforms: dict, fast_px: float, medium_px: float,
             dist_bias: float) -> np.ndarray:
        """(w h,) uint64 complemented wide keys (cpu_keys; row 0 = top) of the
        frame's blocks (frame_blocks) under the renderer's uniform values."""
        w, h = self.size
        scalars = FrameScalars(
            width=int(w), height=int(h), focal=float(uniforms["focal"]), splat_k=float(uniforms["splat_k"]),
            min_facing=float(uniforms["min_facing"]), fast_px=float(fast_px), medium_px=float(medium_px),
            dist_bias=float(dist_bias), depth_scale=float(uniforms["depth_scale"]),
            depth_offset=float(uniforms["depth_offset"]), max_half=float(uniforms["max_half"]),
            has_normal=bool(self.has_normal))
        view = FrameView(view_proj=np.ascontiguousarray(uniforms["view_proj_f64"], np.float64),  # row-major
                         ray_basis=np.asarray(uniforms["ray_basis"], np.float64).reshape(3, 3),
                         eye=np.asarray(uniforms["eye_f64"], np.float64))
        growth = (blocks[:, 1] >> 16).astype(np.uint16).view(np.float16).astype(np.float64)
        splat(blocks, growth, self.soa, view, scalars, self._keys)
        frame = self._keys[:, :self._out.size]
        if frame.shape[0] == 1:
            return frame[0]
        # pairwise (quicker than numpy's reduce along the thread axis)
        np.maximum(frame[0], frame[1], out=self._out)
        for part in frame[2:]:
            np.maximum(self._out, part, out=self._out)
        return self._out


#: What play and export say while the first frame compiles (needs_compiling).
COMPILE_NOTICE = "compiling the cpu point rasteriser for this machine (first run only, ~20 s; cached after)"


def needs_compiling() -> bool:
    """Whether the first cpu frame will compile these loops rather than
    load them: an entry loop neither compiled in this
    process nor found in numba's on-disk cache for this source, so play and
    export can say why the first frame waits. Best effort: it reads numba's
    cache index (an internal), and says False where that is not there."""
    for loop in (splat, *RESOLVE_LOOPS):
        if loop.signatures:
            continue
        try:
            if not loop._cache._cache_file._load_index():
                return True
        except Exception:  # numba's internals changed: say nothing rather than guess
            return False
    return False
