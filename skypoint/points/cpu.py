"""The point rasteriser's "cpu" method (paper §4.3 playback): the single pass
(the packed keys of shaders/points_fast.glsl and points_large.glsl) and, for
display frames, the resolve with its double crack fill (points_resolve.glsl),
as compiled loops. skypoint.gl.points uploads the display frame when a
window shows it, or the keys for the GL resolve of linear frames.

The keys equal shaders/points_key.glsl's where the float arithmetic agrees (a
depth within rounding of a step's edge may land one step off); display frames
equal the GL resolve's to one 8-bit level (tests/test_points_render.py).
Why compiled loops beat llvmpipe's compute shader: docs/playback.md#cpu-rasteriser.
"""
from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import intrinsic

from skypoint.constants import SRGB_LINEAR_LIMIT, SRGB_LINEAR_SLOPE
from skypoint.jit import numba
from skypoint.points.cloud import BUILD_BLOCK

#: The frame's scalars, in the order _splat reads them from its array `f`.
_SCALARS = ("w", "h", "focal", "splat_k", "min_facing", "fast_px", "medium_px", "dist_bias",
            "depth_scale", "depth_offset", "max_half", "has_normal")
#: The cpu keys: the shader's 12-bit depth step over a 32-bit slot (not 20),
#: complemented within 44 bits in a uint64; 0 is an empty pixel. wide_to_packed
#: turns them into the shader's 32-bit keys (linear frames' GL resolve).
_WIDE_MAX = (1 << 44) - 1
#: Slots (points drawn in a frame) the cpu method's keys can tell apart.
WIDE_MAX_SLOTS = 1 << 32
#: Blocks a thread takes in a row before the next thread's turn: near
#: chunks (large splats) come in runs, and this spreads them over the threads.
_STRIPE = 16
#: SIMD lanes of a large splat's row loop (float64 in 256-bit vectors).
_LANES = 4


def _bitcast(source, target) -> intrinsic:
    """A compiled-code intrinsic that reads a value of numba type `source`
    as one of `target`, bit for bit (no conversion; the same width)."""
    def cast(typingctx, x):
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(target))
        return target(source), codegen
    return intrinsic(cast)


_float_bits = _bitcast(types.float64, types.int64)  # float64 -> its bits
_bits_float = _bitcast(types.int64, types.float64)  # bits -> float64
_f32_bits = _bitcast(types.float32, types.int32)  # float32 -> its bits
_bits_f32 = _bitcast(types.int32, types.float32)  # bits -> float32


@numba.njit(cache=True, inline="always")
def _log2_32(x):
    """_log2 in float32, for the classify loop's SIMD lanes (8 where float64
    has 4), to ~2e-7: the key's depth step moves by < 1e-4 of a step."""
    b = _f32_bits(x)
    big = (b & np.int32(0x007FFFFF)) > np.int32(0x003504F3)  # mantissa > sqrt(2)
    # the mantissa in [sqrt(1/2), sqrt(2)): exponent 127, or 126 where it is big
    m = _bits_f32((b & np.int32(0x007FFFFF)) | (np.int32(0x3F800000) - (np.int32(big) << np.int32(23))))
    e = np.float32((b >> np.int32(23)) - np.int32(127) + np.int32(big))
    s = (m - np.float32(1.0)) / (m + np.float32(1.0))  # |s| <= 0.172: s^9 / 9 < 2e-8
    s2 = s * s
    return e + np.float32(2.8853900817779268) * s * (np.float32(1.0) + s2 * (np.float32(1.0 / 3.0) + s2 * (
        np.float32(0.2) + s2 * np.float32(1.0 / 7.0))))


@numba.njit(cache=True, inline="always")
def _log2(x):
    """log2 of x > 0 (normal), to ~1e-9: its exponent plus the log of its
    mantissa m in [sqrt(1/2), sqrt(2)) by the series 2 atanh((m - 1) / (m + 1)),
    cheaper than libm's log2 in the hot loops (one per point, one per pixel
    of a large splat)."""
    b = _float_bits(x)
    e = (b >> 52) - 1023
    m = _bits_float((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # in [1, 2)
    if m > 1.4142135623730951:
        m *= 0.5
        e += 1
    s = (m - 1.0) / (m + 1.0)  # |s| <= 0.172: the next term, s^11 / 11, is < 4e-10
    s2 = s * s
    return e + 2.8853900817779268 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (0.2 + s2 * (1.0 / 7.0 + s2 / 9.0))))


@numba.njit(cache=True, inline="always")
def _wide_key(q, slot):
    """The complemented key of quantised depth q and slot: the shader's key
    with a 32-bit slot (_WIDE_MAX), so a frame may draw more than its 2^20
    points."""
    # in int64, then unsigned: numba widens mixed unsigned arithmetic, and a
    # widened complement would compare above every stored key
    return np.uint64(_WIDE_MAX - ((np.int64(q) << 32) | np.int64(slot)))


@numba.njit(cache=True, inline="always")
def _store(keys, p, q, slot):
    """atomicMax of _wide_key(q, slot) at pixel p."""
    key = _wide_key(q, slot)
    # stored whether or not it wins (a select, not a branch): which point wins
    # a pixel is data, and a branch on it would mispredict
    old = keys[p]
    keys[p] = key if key > old else old


@numba.njit(cache=True, inline="always")
def _depth_q(biased, depth_scale, depth_offset):
    """points_key.glsl's depth step (before truncation) of a depth already
    lengthened by the distance bias."""
    return min(max(_log2(biased) * depth_scale + depth_offset, 0.0), 4094.0)


@numba.njit(cache=True, inline="always")
def _biased_key_q(d, dist, dist_bias, depth_scale, depth_offset):
    """points_key.glsl's point_key depth step (before truncation)."""
    return _depth_q(d * (1.0 + dist_bias * dist / (dist + 0.5)), depth_scale, depth_offset)


@numba.njit(cache=True, inline="always")
def _linear_key_q(q0, e, depth_scale):
    """points_fast.glsl's depth step of a pixel whose depth is the centre's
    (step q0) times 1 + e: log2(1 + e) to second order (e < 5 %)."""
    return min(max(q0 + depth_scale * 1.4426950 * (e - 0.5 * e * e), 0.0), 4094.0)


@numba.njit(cache=True, fastmath=True, boundscheck=False, error_model="numpy")
def _large(keys, slot, x, y, z, ux, uy, uz, vx, vy, vz, px, py, extx, exty, rb, eye, f):
    """points_large.glsl for one point with normals: every pixel of the
    ellipse's screen box (reach extx, exty, as _splat linearised it,
    clipped to max_half) whose centre ray meets it, keyed at the hit's
    depth. Per pixel the ray test as there, with the ray's dot products
    stepped along the row."""
    w, h = int(f[0]), int(f[1])
    dist_bias, depth_scale, depth_offset, max_half = f[7], f[8], f[9], f[10]
    ru = max(np.sqrt(ux * ux + uy * uy + uz * uz), 1e-6)
    rv = max(np.sqrt(vx * vx + vy * vy + vz * vz), 1e-6)
    # unit axes and normal (points_splat.glsl's unpack_surfel)
    sux, suy, suz = ux / ru, uy / ru, uz / ru
    svx, svy, svz = vx / rv, vy / rv, vz / rv
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    nl = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-30)
    nx, ny, nz = nx / nl, ny / nl, nz / nl
    ex, ey = min(extx, max_half), min(exty, max_half)
    lox, loy = max(int(np.ceil(px - ex - 0.5)), 0), max(int(np.ceil(py - ey - 0.5)), 0)
    hix, hiy = min(int(np.floor(px + ex - 0.5)) + 1, w), min(int(np.floor(py + ey - 0.5)) + 1, h)
    # the pixel ray dir(x, y) = ray0 + x ray_x + y ray_y; its dots with n, u, v
    rxx, rxy, rxz = rb[0, 0] * (2.0 / w), rb[0, 1] * (2.0 / w), rb[0, 2] * (2.0 / w)
    ryx, ryy, ryz = rb[1, 0] * (-2.0 / h), rb[1, 1] * (-2.0 / h), rb[1, 2] * (-2.0 / h)
    r0x = rb[2, 0] + rb[0, 0] * (1.0 / w - 1.0) + rb[1, 0] * (1.0 - 1.0 / h)
    r0y = rb[2, 1] + rb[0, 1] * (1.0 / w - 1.0) + rb[1, 1] * (1.0 - 1.0 / h)
    r0z = rb[2, 2] + rb[0, 2] * (1.0 / w - 1.0) + rb[1, 2] * (1.0 - 1.0 / h)
    relx, rely, relz = x - eye[0], y - eye[1], z - eye[2]
    c_n = relx * nx + rely * ny + relz * nz
    c_u = relx * sux + rely * suy + relz * suz
    c_v = relx * svx + rely * svy + relz * svz
    gx_n, gx_u, gx_v = rxx * nx + rxy * ny + rxz * nz, rxx * sux + rxy * suy + rxz * suz, rxx * svx + rxy * svy + rxz * svz
    gy_n, gy_u, gy_v = ryx * nx + ryy * ny + ryz * nz, ryx * sux + ryy * suy + ryz * suz, ryx * svx + ryy * svy + ryz * svz
    a_n = r0x * nx + r0y * ny + r0z * nz + lox * gx_n + loy * gy_n
    a_u = r0x * sux + r0y * suy + r0z * suz + lox * gx_u + loy * gy_u
    a_v = r0x * svx + r0y * svy + r0z * svz + lox * gx_v + loy * gy_v
    inv_ru, inv_rv = 1.0 / ru, 1.0 / rv
    for yy in range(loy, hiy):
        # the row's span of the ellipse (points_large.glsl: a quadratic in t)
        x0, x1 = lox, hix
        l0u, l0v = (c_n * a_u - c_u * a_n) * inv_ru, (c_n * a_v - c_v * a_n) * inv_rv
        l1u, l1v = (c_n * gx_u - c_u * gx_n) * inv_ru, (c_n * gx_v - c_v * gx_n) * inv_rv
        qa = l1u * l1u + l1v * l1v - gx_n * gx_n
        qb = 2.0 * (l0u * l1u + l0v * l1v - a_n * gx_n)
        qc = l0u * l0u + l0v * l0v - a_n * a_n
        disc = qb * qb - 4.0 * qa * qc
        if qa > 1e-12:
            if disc < 0.0:
                x0 = hix
            else:
                root = np.sqrt(disc)
                x0 = max(lox, lox + int(np.floor((-qb - root) / (2.0 * qa))))
                x1 = min(hix, lox + int(np.ceil((-qb + root) / (2.0 * qa))) + 1)
        # the row's pixels without a branch (SIMD lanes): each stores its key
        # where it wins and its ray meets the ellipse, else puts back the key
        # it read. The span is padded to whole rows of _LANES lanes (those past
        # x1 store nothing), so no pixel takes the loop's scalar remainder;
        # the keys have _LANES - 1 slack entries past the frame for them to read.
        for xx in range(x0, x0 + ((max(x1 - x0, 0) + _LANES - 1) & -_LANES)):
            g_n = a_n + (xx - lox) * gx_n
            meets = abs(g_n) >= 1e-8
            ox, oy = xx + 0.5 - px, yy + 0.5 - py
            dist = np.sqrt(ox * ox + oy * oy)
            # the hit's depth c_n / g_n and its lengthening by the distance bias
            # (points_key.glsl: d (1 + bias dist / (dist + 0.5))) by one division
            r = c_n / ((g_n if meets else 1.0) * (dist + 0.5))
            d = r * (dist + 0.5)
            e_u = (d * (a_u + (xx - lox) * gx_u) - c_u) * inv_ru
            e_v = (d * (a_v + (xx - lox) * gx_v) - c_v) * inv_rv
            q = _depth_q(r * (dist + 0.5 + dist_bias * dist), depth_scale, depth_offset)
            key = _wide_key(q, slot)
            p = np.uint64(yy * w + xx)
            old = keys[p]
            keys[p] = key if meets & (e_u * e_u + e_v * e_v <= 1.0) & (d > 0.0) & (key > old) & (xx < x1) else old
        a_n += gy_n
        a_u += gy_u
        a_v += gy_v


@numba.njit(cache=True)
def _square(keys, slot, r, px, py, d0, f):
    """points_large.glsl without normals: a facing square, at least the
    pixel the point is in, keyed at its centre's depth."""
    w, h = int(f[0]), int(f[1])
    splat_k, dist_bias, depth_scale, depth_offset, max_half = f[3], f[7], f[8], f[9], f[10]
    half = 0.5 * min(max(np.floor(splat_k * r / d0 + 0.5), 1.0), 2.0 * max_half)
    lox, loy = max(int(np.ceil(px - half - 0.5)), 0), max(int(np.ceil(py - half - 0.5)), 0)
    hix, hiy = min(int(np.floor(px + half - 0.5)) + 1, w), min(int(np.floor(py + half - 0.5)) + 1, h)
    fx, fy = int(np.floor(px)), int(np.floor(py))
    lox, loy = max(min(lox, fx), 0), max(min(loy, fy), 0)
    hix, hiy = min(max(hix, fx + 1), w), min(max(hiy, fy + 1), h)
    for yy in range(loy, hiy):
        for xx in range(lox, hix):
            ox, oy = xx + 0.5 - px, yy + 0.5 - py
            q = _biased_key_q(d0, np.sqrt(ox * ox + oy * oy), dist_bias, depth_scale, depth_offset)
            _store(keys, yy * w + xx, q, slot)


@numba.njit(cache=True, inline="always")
def _pixel(keys, slot, px, py, q0, f):
    """points_fast.glsl's fast path: the pixel the centre px, py is in, at
    depth step q0 (log2 depth, scaled) lengthened by the distance bias."""
    w, h, dist_bias, depth_scale = int(f[0]), int(f[1]), f[7], f[8]
    ix, iy = int(np.floor(px)), int(np.floor(py))
    if 0 <= ix < w and 0 <= iy < h:
        ox, oy = ix + 0.5 - px, iy + 0.5 - py
        dist = np.sqrt(ox * ox + oy * oy)
        _store(keys, iy * w + ix, _linear_key_q(q0, dist_bias * dist / (dist + 0.5), depth_scale), slot)


@numba.njit(cache=True, inline="always")
def _medium(keys, slot, p0, cols, rows, ox0, oy0, q0, a00, a01, a10, a11, wgu, wgv, f):
    """points_fast.glsl's medium splat: the pixels of its box (cols x rows
    from pixel p0, whose centre is ox0, oy0 from the point's: the classify
    loop clipped it) whose centres map into the unit disc by the inverse
    (a00 a01; a10 a11) of its ellipse's 2x2 map, the depth linearised by
    wgu, wgv."""
    w, dist_bias, depth_scale = int(f[0]), f[7], f[8]
    for r in range(rows):
        oy = oy0 + r
        row = p0 + r * w
        for c in range(cols):
            ox = ox0 + c
            a, b = a00 * ox + a01 * oy, a10 * ox + a11 * oy
            if a * a + b * b > 1.0:
                continue
            dist = np.sqrt(ox * ox + oy * oy)
            e = (1.0 + a * wgu + b * wgv) * (1.0 + dist_bias * dist / (dist + 0.5)) - 1.0  # relative depth change
            _store(keys, row + c, _linear_key_q(q0, e, depth_scale), slot)


@numba.njit(parallel=True, cache=True, fastmath=True, boundscheck=False)
def _splat(blocks, grow, soa, vp, rb, eye, f, keys):
    """Every slot of the frame's blocks into its thread's row of keys (T, w h)
    (cleared here): points_fast.glsl's fast and medium splats, the large ones
    as points_large.glsl. soa: (9, n) float32 x, y, z, U, V (with normals)
    or (4, n) x, y, z and the square's half side (without).

    With normals a block takes two loops: the first classifies each point
    and sets up its splat without branches (skipped: 0, one pixel: 1,
    medium: 2, large: 3), the second draws (no per-point branch). The first
    is float32 in SIMD lanes and also takes each point's depth step and the
    key of a splat that covers one pixel, so the second only stores those
    and draws the medium and large ones. A medium splat whose box holds no
    pixel centre is skipped."""
    w, h = int(f[0]), int(f[1])
    focal, splat_k, min_facing, fast_px, medium_px = f[2], f[3], f[4], f[5], f[6]
    dist_bias, depth_scale, depth_offset, max_half, has_normal = f[7], f[8], f[9], f[10], f[11] != 0.0
    n_threads, n_blocks = keys.shape[0], blocks.shape[0]
    m00, m01, m02, m03 = vp[0, 0], vp[0, 1], vp[0, 2], vp[0, 3]
    m10, m11, m12, m13 = vp[1, 0], vp[1, 1], vp[1, 2], vp[1, 3]
    m20, m21, m22, m23 = vp[2, 0], vp[2, 1], vp[2, 2], vp[2, 3]
    m30, m31, m32, m33 = vp[3, 0], vp[3, 1], vp[3, 2], vp[3, 3]
    # min_facing < 0: back-facing beyond the margin is dn < 0 and dn^2 > min_facing^2 |n|^2 |e|^2
    facing2, fast2, medium2 = min_facing * min_facing, fast_px * fast_px, medium_px * medium_px
    # the classify loop's values in float32 (the shader's precision): twice
    # the SIMD lanes of float64. It projects the points relative to the eye
    # (the translation taken into the matrix in float64), so far from the
    # origin the projection keeps the float32 positions' own precision.
    f32 = np.float32
    e0, e1, e2 = f32(eye[0]), f32(eye[1]), f32(eye[2])
    ex0, ey0, ez0 = float(e0), float(e1), float(e2)
    a00, a01, a02, a03 = f32(m00), f32(m01), f32(m02), f32(m00 * ex0 + m01 * ey0 + m02 * ez0 + m03)
    a10, a11, a12, a13 = f32(m10), f32(m11), f32(m12), f32(m10 * ex0 + m11 * ey0 + m12 * ez0 + m13)
    a20, a21, a22, a23 = f32(m20), f32(m21), f32(m22), f32(m20 * ex0 + m21 * ey0 + m22 * ez0 + m23)
    a30, a31, a32, a33 = f32(m30), f32(m31), f32(m32), f32(m30 * ex0 + m31 * ey0 + m32 * ez0 + m33)
    b00, b01, b02 = f32(rb[0, 0]), f32(rb[0, 1]), f32(rb[0, 2])
    b10, b11, b12 = f32(rb[1, 0]), f32(rb[1, 1]), f32(rb[1, 2])
    b20, b21, b22 = f32(rb[2, 0]), f32(rb[2, 1]), f32(rb[2, 2])
    wf, hf, mh, focal32 = f32(w), f32(h), f32(max_half), f32(focal)
    facing2_32, fast2_32, medium2_32 = f32(facing2), f32(fast2), f32(medium2)
    zero, half, one, reach2, sliver = f32(0.0), f32(0.5), f32(1.0), f32(1.1025), f32(1e-4)
    dscale32, doff32 = f32(depth_scale), f32(depth_offset)
    bias32, kscale32 = f32(dist_bias), f32(depth_scale * 1.4426950)
    for t in numba.prange(n_threads):
        out = keys[t]
        out[:] = 0
        # per point of a block: px, py, inverse map, depth slopes, reach, q0, box corner's offset
        setup = np.empty((13, 64), np.float32)
        # a medium splat's first pixel, columns, rows; a one-pixel splat's pixel and depth step
        box = np.empty((5, 64), np.int32)
        kind = np.empty(64, np.int32)
        order = np.empty(64, np.int32)
        ones = np.empty(64, np.int32)
        for stripe in range(t * _STRIPE, n_blocks, n_threads * _STRIPE):
            for b in range(stripe, min(stripe + _STRIPE, n_blocks)):
                first, count, g = blocks[b, 0], blocks[b, 1] & 0xFFFF, grow[b]
                if not has_normal:
                    for k in range(count):
                        i, slot = first + k, b * 64 + k
                        x, y, z = soa[0, i], soa[1, i], soa[2, i]
                        cx = m00 * x + m01 * y + m02 * z + m03
                        cy = m10 * x + m11 * y + m12 * z + m13
                        cz = m20 * x + m21 * y + m22 * z + m23
                        d = m30 * x + m31 * y + m32 * z + m33
                        if d <= 0.0 or cz < -d or cz > d:
                            continue
                        px, py = (cx / d * 0.5 + 0.5) * w, (0.5 - cy / d * 0.5) * h
                        if px < -max_half or py < -max_half or px > w + max_half or py > h + max_half:
                            continue
                        r = soa[3, i] * g
                        if splat_k * r < 1.5 * d:  # the square rounds to 1 px
                            _pixel(out, slot, px, py, _log2(d) * depth_scale + depth_offset, f)
                        else:
                            _square(out, slot, r, px, py, d, f)
                    continue
                g32 = np.float32(g)
                for k in range(count):
                    i = first + k
                    # the point from the eye, and the eye from the point (facing)
                    x, y, z = soa[0, i] - e0, soa[1, i] - e1, soa[2, i] - e2
                    cx = a00 * x + a01 * y + a02 * z + a03
                    cy = a10 * x + a11 * y + a12 * z + a13
                    cz = a20 * x + a21 * y + a22 * z + a23
                    d = a30 * x + a31 * y + a32 * z + a33
                    inv_d = one / d
                    ndx, ndy = cx * inv_d, cy * inv_d
                    px, py = (ndx * half + half) * wf, (half - ndy * half) * hf
                    inside = ((d > zero) & (cz >= -d) & (cz <= d) & (px >= -mh) & (py >= -mh)
                              & (px <= wf + mh) & (py <= hf + mh))
                    ux, uy, uz = soa[3, i] * g32, soa[4, i] * g32, soa[5, i] * g32
                    vx, vy, vz = soa[6, i] * g32, soa[7, i] * g32, soa[8, i] * g32
                    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
                    ex, ey, ez = -x, -y, -z
                    dn = nx * ex + ny * ey + nz * ez
                    back = (dn < zero) & (dn * dn > facing2_32 * (nx * nx + ny * ny + nz * nz) * (ex * ex + ey * ey + ez * ez))
                    # the bounding sphere, stretched off-axis by <= 1 / cos^2, under fast_px
                    rx, ry, rz = ndx * b00 + ndy * b10 + b20, ndx * b01 + ndy * b11 + b21, ndx * b02 + ndy * b12 + b22
                    s = focal32 * (rx * rx + ry * ry + rz * rz)
                    fast = max(ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz) * s * s < fast2_32 * d * d
                    # the ellipse's 2x2 map from its unit disc to pixels
                    tx, ty = half * wf * inv_d, -half * hf * inv_d
                    cuw, cvw = a30 * ux + a31 * uy + a32 * uz, a30 * vx + a31 * vy + a32 * vz
                    dux = (a00 * ux + a01 * uy + a02 * uz - ndx * cuw) * tx
                    duy = (a10 * ux + a11 * uy + a12 * uz - ndy * cuw) * ty
                    dvx = (a00 * vx + a01 * vy + a02 * vz - ndx * cvw) * tx
                    dvy = (a10 * vx + a11 * vy + a12 * vz - ndy * cvw) * ty
                    ext2x, ext2y = reach2 * (dux * dux + dvx * dvx), reach2 * (duy * duy + dvy * dvy)
                    det = dux * dvy - dvx * duy
                    small = (ext2x <= medium2_32) & (ext2y <= medium2_32)
                    one_px = fast | (small & (abs(det) <= sliver))  # an edge-on sliver: its pixel
                    inv_det = one / det
                    setup[0, k], setup[1, k] = px, py
                    setup[2, k], setup[3, k] = dvy * inv_det, -dvx * inv_det
                    setup[4, k], setup[5, k] = -duy * inv_det, dux * inv_det
                    setup[6, k], setup[7, k] = cuw * inv_d, cvw * inv_d
                    reach_x, reach_y = np.sqrt(ext2x), np.sqrt(ext2y)
                    setup[8, k], setup[9, k] = reach_x, reach_y
                    setup[10, k] = _log2_32(d) * dscale32 + doff32  # the centre's depth step
                    # a medium splat's box, clipped to the frame (clamped first: no
                    # out-of-range conversions in the lanes of other kinds)
                    lox = min(max(np.ceil(px - reach_x - half), zero), wf)
                    loy = min(max(np.ceil(py - reach_y - half), zero), hf)
                    hix = min(max(np.floor(px + reach_x - half), -one), wf - one)
                    hiy = min(max(np.floor(py + reach_y - half), -one), hf - one)
                    setup[11, k], setup[12, k] = lox + half - px, loy + half - py
                    box[0, k] = np.int32(loy) * np.int32(w) + np.int32(lox)
                    box[1, k] = max(np.int32(hix - lox + one), np.int32(0))
                    box[2, k] = max(np.int32(hiy - loy + one), np.int32(0))
                    # one pixel's key here, in the lanes: a fast point's (the pixel its
                    # centre is in) or a medium splat's whose box is one pixel (if its
                    # centre is in the ellipse). The depth step as _linear_key_q: the
                    # centre's step split into whole and fraction (exact) so the sum
                    # keeps float64's precision where it matters, at the step's edge
                    fx = min(max(np.floor(px), -one), wf)
                    fy = min(max(np.floor(py), -one), hf)
                    sx, sy = (fx, fy) if one_px else (lox, loy)
                    ox, oy = sx + half - px, sy + half - py
                    ea, eb = setup[2, k] * ox + setup[3, k] * oy, setup[4, k] * ox + setup[5, k] * oy
                    dist = np.sqrt(ox * ox + oy * oy)
                    lengthen = bias32 * dist / (dist + half)
                    e = lengthen if one_px else (one + ea * setup[6, k] + eb * setup[7, k]) * (one + lengthen) - one
                    q0 = setup[10, k]
                    whole = np.floor(q0)
                    step = min(max(whole + np.floor((q0 - whole) + kscale32 * (e - half * e * e)), zero), f32(4094.0))
                    box[3, k] = np.int32(sy) * np.int32(w) + np.int32(sx)
                    box[4, k] = np.int32(step)
                    single = ((one_px & (fx >= zero) & (fy >= zero) & (fx < wf) & (fy < hf))
                              | (~one_px & small & (hix == lox) & (hiy == loy) & (ea * ea + eb * eb <= one)))
                    # a medium splat whose box holds no pixel centre draws nothing
                    multi = ~one_px & small & (hix >= lox) & (hiy >= loy) & ((hix > lox) | (hiy > loy))
                    kind[k] = np.int32(inside & ~back) * (np.int32(single) + np.int32(multi) * np.int32(2)
                                                          + np.int32(~one_px & ~small) * np.int32(3))
                # the points listed by what is left to do (without a branch): store
                # a key, or draw a medium or large splat. Branching per point on its
                # kind would mispredict (most medium splats' boxes are empty or
                # one pixel)
                n_one, n_draw = 0, 0
                for k in range(count):
                    c = kind[k]
                    ones[n_one] = k
                    n_one += c == 1
                    order[n_draw] = k
                    n_draw += c >= 2
                for j in range(n_one):
                    k = ones[j]
                    _store(out, box[3, k], box[4, k], b * 64 + k)
                for j in range(n_draw):
                    k = order[j]
                    c = kind[k]
                    # the draw in float64 (the keys' depth steps are the shader's to ~1e-9)
                    slot, px, py = b * 64 + k, float(setup[0, k]), float(setup[1, k])
                    if c == 3:
                        i = first + k
                        _large(out, slot, soa[0, i], soa[1, i], soa[2, i], soa[3, i] * g, soa[4, i] * g, soa[5, i] * g,
                               soa[6, i] * g, soa[7, i] * g, soa[8, i] * g, px, py, float(setup[8, k]),
                               float(setup[9, k]), rb, eye, f)
                        continue
                    q0 = float(setup[10, k])
                    _medium(out, slot, box[0, k], box[1, k], box[2, k], float(setup[11, k]), float(setup[12, k]),
                            q0, float(setup[2, k]), float(setup[3, k]), float(setup[4, k]), float(setup[5, k]),
                            float(setup[6, k]), float(setup[7, k]), f)


class CpuRasteriser:
    """The cpu method's frames for one PointCloud's points as PointRenderer
    packs them (pack_points: the same half-float surfels and RGB9E5
    colours): their packed keys, and the display frame of those keys.
    cube: the sky's (6, f, f, 3) float32 faces (sky_cube)."""

    def __init__(self, pts: np.ndarray, surf: np.ndarray, has_normal: bool, size: tuple[int, int],
                 cube: np.ndarray):
        # (9, n) or (4, n) float32: x, y, z, then U, V or the square's half side
        # (filled in blocks: no whole-array temporaries beside it)
        n, extra = len(pts), 6 if has_normal else 1
        self.soa = np.empty((3 + extra, n), np.float32)
        self.soa[:3] = pts[:, :3].view(np.float32).T
        for a in range(0, n, BUILD_BLOCK):
            halves = np.ascontiguousarray(surf[a:a + BUILD_BLOCK, :3]).view(np.float16)
            self.soa[3:, a:a + len(halves)] = halves[:, :extra].T
        self.has_normal = has_normal
        self.size = size
        self.colour = np.ascontiguousarray(pts[:, 3])
        self.cube = cube
        threads = numba.get_num_threads()
        # each thread's frame of keys, then _LANES - 1 slack entries (_large's rows)
        self._keys = np.zeros((threads, size[0] * size[1] + _LANES - 1), np.uint64)
        self._out = np.zeros(size[0] * size[1], np.uint64)
        self._srgb = np.zeros(len(pts), np.uint32)  # srgb_colours at exposure:
        self._srgb_exposure: float | None = None

    def display(self, keys: np.ndarray, blocks: np.ndarray, exposure: float, ray_basis: np.ndarray,
                depth_scale: float, fill_min: int, depth_tol: float, top_rgb: bool = False) -> np.ndarray:
        """resolve_srgb's frame of the keys (which it overwrites), the points'
        sRGB colours recomputed only when the exposure changes."""
        if self._srgb_exposure != exposure:
            srgb_colours(self.colour, float(exposure), self._srgb)
            self._srgb_exposure = exposure
        return resolve_srgb(keys, blocks, self.colour, self._srgb, exposure, self.cube, ray_basis, self.size,
                            depth_scale, fill_min, depth_tol, top_rgb)

    def keys(self, blocks: np.ndarray, uniforms: dict, fast_px: float, medium_px: float,
             dist_bias: float) -> np.ndarray:
        """(w h,) uint64 complemented wide keys (_store; row 0 = top) of the frame's blocks
        (frame_blocks) under PointRenderer's uniform values."""
        w, h = self.size
        vals = {"w": w, "h": h, "focal": uniforms["focal"], "splat_k": uniforms["splat_k"],
                "min_facing": uniforms["min_facing"], "fast_px": fast_px, "medium_px": medium_px,
                "dist_bias": dist_bias, "depth_scale": uniforms["depth_scale"],
                "depth_offset": uniforms["depth_offset"], "max_half": uniforms["max_half"],
                "has_normal": float(self.has_normal)}
        f = np.array([vals[k] for k in _SCALARS], np.float64)
        vp = np.ascontiguousarray(uniforms["view_proj_f64"], np.float64)  # row-major
        rb = np.asarray(uniforms["ray_basis"], np.float64).reshape(3, 3)
        eye = np.asarray(uniforms["eye_f64"], np.float64)
        grow = (blocks[:, 1] >> 16).astype(np.uint16).view(np.float16).astype(np.float64)
        _splat(blocks, grow, self.soa, vp, rb, eye, f, self._keys)
        frame = self._keys[:, :self._out.size]
        if frame.shape[0] == 1:
            return frame[0]
        # pairwise (quicker than numpy's reduce along the thread axis)
        np.maximum(frame[0], frame[1], out=self._out)
        for part in frame[2:]:
            np.maximum(self._out, part, out=self._out)
        return self._out


# --- the resolve of display frames ---------------------------------------------
# points_resolve.glsl's packed resolve and its crack fill for DISPLAY frames,
# here too: on llvmpipe these loops beat the fullscreen pass and the fill's
# three dispatches (docs/playback.md#cpu-rasteriser).


@numba.njit(cache=True, inline="always")
def _rgb9e5(c):
    """points_rgb9e5.glsl's decode_rgb9e5: (r, g, b) of packed colour c."""
    scale = 2.0 ** (float(c >> np.uint32(27)) - 24.0)
    return (float(c & np.uint32(511)) * scale, float((c >> np.uint32(9)) & np.uint32(511)) * scale,
            float((c >> np.uint32(18)) & np.uint32(511)) * scale)


@numba.njit(cache=True, inline="always")
def _srgb8(c):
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
def _rgba(r, g, b):
    """The display frame's RGBA word (alpha 255) of 8-bit sRGB r, g, b."""
    return (np.uint32(r) | (np.uint32(g) << np.uint32(8)) | (np.uint32(b) << np.uint32(16))
            | np.uint32(0xFF000000))


@numba.njit(cache=True, inline="always")
def _sky(cube, f, dx, dy, dz):
    """The cube map sky towards (dx, dy, dz), (r, g, b): GL's face selection
    (OpenGL 4.5 table 8.19) and bilinear filter within the face, clamped
    at its edges. cube: skypoint.gl.points.sky_cube's (6, f, f, 3)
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


@numba.njit(cache=True, inline="always")
def _winner(k, blocks):
    """Index of the point holding stored (complemented) key k."""
    slot = (np.uint64(_WIDE_MAX) - k) & np.uint64(0xFFFFFFFF)
    return blocks[slot >> np.uint64(6), 0] + (slot & np.uint64(63))


@numba.njit(cache=True, inline="always")
def _depth_step(k):
    """The depth step (12 bits) of stored wide key k != 0."""
    return int((np.uint64(_WIDE_MAX) - k) >> np.uint64(32))


@numba.njit(cache=True)
def _fill(keys, blocks, colour, exposure, w, h, p, fill_min, log_tol, out_rgb):
    """points_resolve.glsl's fill of empty pixel p: whether it is a crack (at
    least fill_min of its 8 neighbours covered), its value (the mean of the
    neighbours within log_tol, in key steps, of the nearest) into out_rgb,
    and the nearest neighbour's key (the first in scan order at the least
    depth step). The key's depth step stands for its depth bucket: both
    are monotone in the depth, so the comparisons are the same."""
    x, y = p % w, p // w
    covered, nearest_q, nearest_key = 0, 1 << 30, np.uint64(0)
    for dy in range(-1, 2):
        for dx in range(-1, 2):
            qx, qy = x + dx, y + dy
            if (dx == 0 and dy == 0) or qx < 0 or qy < 0 or qx >= w or qy >= h:
                continue
            k = keys[qy * w + qx]
            if k == 0:
                continue
            covered += 1
            q = _depth_step(k)
            if q < nearest_q:
                nearest_q, nearest_key = q, k
    if covered < fill_min:
        return False, nearest_key
    m, r, g, b = 0.0, 0.0, 0.0, 0.0
    for dy in range(-1, 2):
        for dx in range(-1, 2):
            qx, qy = x + dx, y + dy
            if qx < 0 or qy < 0 or qx >= w or qy >= h:
                continue
            k = keys[qy * w + qx]
            if k == 0 or _depth_step(k) - nearest_q > log_tol:
                continue
            cr, cg, cb = _rgb9e5(colour[_winner(k, blocks)])
            r, g, b, m = r + cr, g + cg, b + cb, m + 1.0
    out_rgb[0], out_rgb[1], out_rgb[2] = r / m * exposure, g / m * exposure, b / m * exposure
    return True, nearest_key


#: Display-linear values per step of the sky's sRGB table (srgb_table).
_SRGB_STEPS = 65535


def srgb_table() -> np.ndarray:
    """(_SRGB_STEPS + 1,) uint32: _srgb8 of each step c / _SRGB_STEPS, for
    the sky's pixels (a step moves the 8-bit value by <= 0.05 of a level);
    words, not bytes, for SIMD lanes to gather."""
    return _srgb_table(_SRGB_STEPS)


@numba.njit(cache=True)
def _srgb_table(steps):
    out = np.empty(steps + 1, np.uint32)
    for i in range(steps + 1):
        out[i] = _srgb8(i / steps)
    return out


@numba.njit(cache=True, inline="always")
def _srgb_lut(lut, r, g, b):
    """RGBA word (alpha 255) of display-linear (r, g, b) by the table."""
    n = len(lut) - 1
    ir = int(min(max(r, 0.0), 1.0) * n + 0.5)
    ig = int(min(max(g, 0.0), 1.0) * n + 0.5)
    ib = int(min(max(b, 0.0), 1.0) * n + 0.5)
    return _rgba(lut[ir], lut[ig], lut[ib])


@numba.njit(cache=True, fastmath=True, boundscheck=False)
def srgb_colours(colour, exposure, out):
    """out (n,) uint32: each RGB9E5 colour x exposure as GL's 8-bit sRGB
    target holds it (r | g << 8 | b << 16 | 255 << 24): the display
    resolve's per-pixel work becomes one load, for as long as the exposure
    holds."""
    for i in range(len(colour)):  # serial: once per exposure, and a parallel loop is slow to compile
        r, g, b = _rgb9e5(colour[i])
        out[i] = _rgba(_srgb8(r * exposure), _srgb8(g * exposure), _srgb8(b * exposure))


@numba.njit(cache=True, inline="always")
def _put(image, rgb, h, x, y, word):
    """Pixel x, y (row 0 = top) of a display frame, RGBA word `word`: into
    rgb (h, w, 3) bytes, top row first, where it has rows (a frame read back),
    else into image (h, w) RGBA words, bottom row first (a GL texture's)."""
    if rgb.shape[0]:
        rgb[y, x, 0] = np.uint8(word & np.uint32(0xFF))
        rgb[y, x, 1] = np.uint8((word >> np.uint32(8)) & np.uint32(0xFF))
        rgb[y, x, 2] = np.uint8((word >> np.uint32(16)) & np.uint32(0xFF))
    else:
        image[h - 1 - y, x] = word


@numba.njit(cache=True, inline="always")
def _frame_size(image, rgb):
    """(h, w) of a display frame held in image or rgb (_put: the one with rows)."""
    return max(image.shape[0], rgb.shape[0]), max(image.shape[1], rgb.shape[1])


@numba.njit(parallel=True, cache=True, fastmath=True, boundscheck=False)
def _resolve_rows(keys, blocks, srgb, exposure, cube, lut, rb, image, rgb, row_cracks, row_count, n_threads):
    """Covered pixels show their winner's colour (srgb: srgb_colours'),
    empty ones the sky; an empty one with a covered edge neighbour is a
    crack candidate: row y's columns into row_cracks[y, :row_count[y]], in
    order, with no pass over the whole frame to list them. Into image or rgb
    (_put: the one with rows). The rows are dealt out to the n_threads
    threads in turn, as the sky, whose pixels cost most, is a band. A row's
    sky pixels are listed as it goes and their sky taken after, in SIMD
    lanes."""
    h, w = _frame_size(image, rgb)
    faces, flat = cube.shape[1], cube.reshape(-1)
    for t in numba.prange(n_threads):
        sky_x = np.empty(w, np.int64)  # the row's sky pixels, and their words
        sky_word = np.empty(w, np.uint32)
        for y in range(t, h, n_threads):
            ndy = 1.0 - (y + 0.5) / h * 2.0
            n, m = 0, 0
            for x in range(w):
                p = y * w + x
                k = keys[p]
                if k != 0:
                    _put(image, rgb, h, x, y, srgb[_winner(k, blocks)])
                    continue
                sky_x[m] = x
                m += 1
                ax, bx, ay, by = max(x - 1, 0), min(x + 1, w - 1), max(y - 1, 0), min(y + 1, h - 1)
                row_cracks[y, n] = x
                n += (keys[y * w + ax] | keys[y * w + bx] | keys[ay * w + x] | keys[by * w + x]) != 0
            row_count[y] = n
            for j in range(m):
                ndx = (sky_x[j] + 0.5) / w * 2.0 - 1.0
                r, g, b = _sky(flat, faces, ndx * rb[0, 0] + ndy * rb[1, 0] + rb[2, 0],
                               ndx * rb[0, 1] + ndy * rb[1, 1] + rb[2, 1], ndx * rb[0, 2] + ndy * rb[1, 2] + rb[2, 2])
                sky_word[j] = _srgb_lut(lut, r * exposure, g * exposure, b * exposure)
            for j in range(m):
                _put(image, rgb, h, sky_x[j], y, sky_word[j])


@numba.njit(cache=True)
def _fill_cracks(keys, blocks, colour, exposure, image, rgb, row_cracks, row_count, fill_min, log_tol):
    """The fill pass, twice (points_resolve.glsl's stages 1-3): fill the
    candidates (_resolve_rows' lists, in scan order), give each filled one
    its nearest neighbour's key, fill the ones still empty from those. Into
    image or rgb, as _resolve_rows."""
    h, w = _frame_size(image, rgb)
    cracks = np.empty(row_count.sum(), np.int64)
    n = 0
    for y in range(h):
        for i in range(row_count[y]):
            cracks[n] = y * w + row_cracks[y, i]
            n += 1
    mean = np.empty(3)
    taken = np.zeros(len(cracks), np.uint64)
    for stage in range(2):
        for j in range(len(cracks)):
            p = cracks[j]
            if stage == 1 and keys[p] != 0:
                continue  # filled by the first
            filled, key = _fill(keys, blocks, colour, exposure, w, h, p, fill_min, log_tol, mean)
            if filled:
                _put(image, rgb, h, p % w, p // w, _rgba(_srgb8(mean[0]), _srgb8(mean[1]), _srgb8(mean[2])))
                taken[j] = key
        if stage == 0:
            for j in range(len(cracks)):
                if taken[j] != 0:
                    keys[cracks[j]] = taken[j]


_LUT: list[np.ndarray] = []  # srgb_table(), made on first use (it compiles a loop)


def resolve_srgb(keys: np.ndarray, blocks: np.ndarray, colour: np.ndarray, srgb: np.ndarray, exposure: float,
                 cube: np.ndarray, ray_basis: np.ndarray, size: tuple[int, int], depth_scale: float,
                 fill_min: int, depth_tol: float, top_rgb: bool = False) -> np.ndarray:
    """(h, w, 4) uint8 sRGB frame (alpha 255; bottom row first, as GL's
    textures), or with top_rgb the (h, w, 3) frame top row first (as read
    back: written so, not flipped after), of the packed keys
    (w h,) uint64 (wide: _store), which the crack fill's second round overwrites (its
    fills take their nearest neighbour's key): points_resolve.glsl's packed
    DISPLAY resolve and fill pass. colour: (n,) uint32 RGB9E5, srgb: the
    same at this exposure (srgb_colours); cube: (6, f, f, 3) float32 sky
    faces (sky_cube); depth_tol: relative, as the shader's DEPTH_TOL, taken
    here in key steps (depth_scale per octave)."""
    w, h = size
    # the frame's array, and an empty one of the other layout (_put)
    image = np.empty((0 if top_rgb else h, w), np.uint32)
    rgb = np.empty((h if top_rgb else 0, w, 3), np.uint8)
    row_cracks = np.empty((h, w), np.int32)  # only the candidates' entries are written
    row_count = np.empty(h, np.int64)
    rb = np.asarray(ray_basis, np.float64).reshape(3, 3)
    if not _LUT:
        _LUT.append(srgb_table())
    _resolve_rows(keys, blocks, srgb, float(exposure), cube, _LUT[0], rb, image, rgb, row_cracks, row_count,
                  numba.get_num_threads())
    # the shader compares bucket depths d_k > d_nearest (1 + tol): here key
    # steps, q_k - q_nearest > log2(1 + tol) depth_scale
    log_tol = float(np.log2(1.0 + depth_tol) * depth_scale)
    _fill_cracks(keys, blocks, colour, float(exposure), image, rgb, row_cracks, row_count, int(fill_min), log_tol)
    return rgb if top_rgb else image.view(np.uint8).reshape(h, w, 4)


#: What play and export say while the first frame compiles (needs_compiling).
COMPILE_NOTICE = "compiling the cpu point rasteriser for this machine (first run only, ~20 s; cached after)"


def needs_compiling() -> bool:
    """Whether the first cpu frame will compile these loops rather than
    load them: an entry loop neither compiled in this
    process nor found in numba's on-disk cache for this source, so play and
    export can say why the first frame waits. Best effort: it reads numba's
    cache index (an internal), and says False where that is not there."""
    for loop in (_splat, _resolve_rows, _fill_cracks, srgb_colours, _srgb_table):
        if loop.signatures:
            continue
        try:
            if not loop._cache._cache_file._load_index():
                return True
        except Exception:  # numba's internals changed: say nothing rather than guess
            return False
    return False


def wide_to_packed(keys: np.ndarray) -> np.ndarray:
    """(m,) uint32 keys of the shader's packing (points_key.glsl: 12-bit depth
    step over a 20-bit slot, complemented) of the cpu method's wide keys, for
    the GL resolve of linear frames; the frame's slots must be < 2^20."""
    k = np.asarray(keys, np.uint64)
    inner = np.uint64(_WIDE_MAX) - k  # (step << 32) | slot where covered
    packed = ((inner >> np.uint64(32)) << np.uint64(20)) | (inner & np.uint64(0xFFFFF))
    return np.where(k == 0, np.uint32(0), (np.uint64(0xFFFFFFFF) - packed).astype(np.uint32))
