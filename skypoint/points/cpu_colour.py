"""The cpu resolve's colours (skypoint.points.cpu_resolve): RGB9E5 decoding,
8-bit sRGB as GL stores it (points_sky.glsl's fast_srgb) and by table, the
points' display words at an exposure, and the cube map sky lookup.
"""
from __future__ import annotations

import numpy as np

from skypoint.constants import SRGB_LINEAR_LIMIT, SRGB_LINEAR_SLOPE
from skypoint.jit import numba


@numba.njit(cache=True, inline="always")
def rgb9e5_decode(c):
    """points_rgb9e5.glsl's decode_rgb9e5: (r, g, b) of packed colour c."""
    scale = 2.0 ** (float(c >> np.uint32(27)) - 24.0)
    return (float(c & np.uint32(511)) * scale, float((c >> np.uint32(9)) & np.uint32(511)) * scale,
            float((c >> np.uint32(18)) & np.uint32(511)) * scale)


@numba.njit(cache=True, inline="always")
def srgb8(c):
    """points_sky.glsl's fast_srgb of display-linear c, as GL stores it into
    an 8-bit unorm target (rounded): the sRGB curve's linear segment
    (skypoint.constants), its power segment fitted as the shader does."""
    c = min(max(c, 0.0), 1.0)
    if c < SRGB_LINEAR_LIMIT:
        v = SRGB_LINEAR_SLOPE * c
    else:
        s1 = np.sqrt(c)
        s2 = np.sqrt(s1)
        v = 0.6423819242 * s1 + 0.7120918456 * s2 - 0.3368622549 * np.sqrt(s2) - 0.0175683630 * c
    return np.uint8(int(min(max(v, 0.0), 1.0) * 255.0 + 0.5))


@numba.njit(cache=True, inline="always")
def rgba_word(r, g, b):
    """The display frame's RGBA word (alpha 255) of 8-bit sRGB r, g, b."""
    return (np.uint32(r) | (np.uint32(g) << np.uint32(8)) | (np.uint32(b) << np.uint32(16))
            | np.uint32(0xFF000000))


@numba.njit(cache=True, inline="always")
def sky_cube_rgb(cube, f, dx, dy, dz):
    """The cube map sky towards (dx, dy, dz), (r, g, b): GL's face selection
    (OpenGL 4.5 table 8.19) and bilinear filter within the face, clamped
    at its edges. cube: skypoint.points.pack.sky_cube's (6, f, f, 3)
    faces, flattened (one index computation per texel, unsigned: numba
    wraps negative indices, which cost a select per index). Without a
    branch (the face by selects), so a row's sky pixels take SIMD lanes, the
    texels gathered."""
    ax, ay, az = abs(dx), abs(dy), abs(dz)
    xmaj = (ax >= ay) & (ax >= az)
    ymaj = ~xmaj & (ay >= az)
    ma = ax if xmaj else (ay if ymaj else az)
    fi = (0 if dx >= 0.0 else 1) if xmaj else ((2 if dy >= 0.0 else 3) if ymaj else (4 if dz >= 0.0 else 5))
    sc = (-dz if dx >= 0.0 else dz) if xmaj else (dx if ymaj else (dx if dz >= 0.0 else -dx))
    tc = -dy if xmaj else ((dz if dy >= 0.0 else -dz) if ymaj else -dy)
    half = 0.5 * f / ma
    u = sc * half + 0.5 * f - 0.5
    v = tc * half + 0.5 * f - 0.5
    u0, v0 = int(np.floor(u)), int(np.floor(v))
    fu, fv = u - u0, v - v0
    ua, ub = min(max(u0, 0), f - 1), min(max(u0 + 1, 0), f - 1)
    va, vb = min(max(v0, 0), f - 1), min(max(v0 + 1, 0), f - 1)
    row_a, row_b = (fi * f + va) * f, (fi * f + vb) * f
    i00, i01 = np.uint64(3 * (row_a + ua)), np.uint64(3 * (row_a + ub))
    i10, i11 = np.uint64(3 * (row_b + ua)), np.uint64(3 * (row_b + ub))
    w00, w01, w10, w11 = (1.0 - fu) * (1.0 - fv), fu * (1.0 - fv), (1.0 - fu) * fv, fu * fv
    one, two = np.uint64(1), np.uint64(2)
    r = w00 * cube[i00] + w01 * cube[i01] + w10 * cube[i10] + w11 * cube[i11]
    g = w00 * cube[i00 + one] + w01 * cube[i01 + one] + w10 * cube[i10 + one] + w11 * cube[i11 + one]
    b = w00 * cube[i00 + two] + w01 * cube[i01 + two] + w10 * cube[i10 + two] + w11 * cube[i11 + two]
    return r, g, b



#: Display-linear values per step of the sky's sRGB table (srgb_table).
_SRGB_STEPS = 65535


def srgb_table() -> np.ndarray:
    """(_SRGB_STEPS + 1,) uint32: srgb8 of each step c / _SRGB_STEPS, for
    the sky's pixels (a step moves the 8-bit value by <= 0.05 of a level);
    words, not bytes, for SIMD lanes to gather."""
    return _srgb_table(_SRGB_STEPS)


@numba.njit(cache=True)
def _srgb_table(steps):
    out = np.empty(steps + 1, np.uint32)
    for i in range(steps + 1):
        out[i] = srgb8(i / steps)
    return out


@numba.njit(cache=True, inline="always")
def srgb_lut_word(lut, r, g, b):
    """RGBA word (alpha 255) of display-linear (r, g, b) by the table."""
    n = len(lut) - 1
    ir = int(min(max(r, 0.0), 1.0) * n + 0.5)
    ig = int(min(max(g, 0.0), 1.0) * n + 0.5)
    ib = int(min(max(b, 0.0), 1.0) * n + 0.5)
    return rgba_word(lut[ir], lut[ig], lut[ib])


@numba.njit(cache=True, fastmath=True, boundscheck=False)
def srgb_colours(colour, exposure, out):
    """out (n,) uint32: each RGB9E5 colour x exposure as GL's 8-bit sRGB
    target holds it (r | g << 8 | b << 16 | 255 << 24): the display
    resolve's per-pixel work becomes one load, for as long as the exposure
    holds."""
    for i in range(len(colour)):  # serial: once per exposure, and a parallel loop is slow to compile
        r, g, b = rgb9e5_decode(colour[i])
        out[i] = rgba_word(srgb8(r * exposure), srgb8(g * exposure), srgb8(b * exposure))


#: The compiled loops a first frame runs (skypoint.points.cpu.needs_compiling).
ENTRY_LOOPS = (srgb_colours, _srgb_table)

_LUT: list[np.ndarray] = []  # srgb_table(), made on first use (it compiles a loop)


def srgb_lut() -> np.ndarray:
    """srgb_table(), made once per process."""
    if not _LUT:
        _LUT.append(srgb_table())
    return _LUT[0]
