"""The cpu single pass's splats (skypoint.points.cpu_splat draws them): one
pixel, a medium splat's box, a large surfel (points_large.glsl) and a
facing square, each into a thread's row of wide keys (cpu_keys), and the
named structures they read: the frame's scalars and view, and the rows of
the classify loop's per-point setup.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from skypoint.jit import numba
from skypoint.points.cpu_keys import biased_key_q, depth_q, linear_key_q, store_key, wide_key

#: The frame's scalars (CpuRasteriser.keys): width, height (px, int); focal
#: (px); splat_k (px per m at 1 m); min_facing (cos); fast_px, medium_px,
#: max_half (px); dist_bias; depth_scale, depth_offset (key steps); has_normal.
FrameScalars = namedtuple("FrameScalars", ("width", "height", "focal", "splat_k", "min_facing", "fast_px",
                                           "medium_px", "dist_bias", "depth_scale", "depth_offset", "max_half",
                                           "has_normal"))
#: The frame's camera in float64: view_proj (4, 4) row-major, ray_basis (3, 3)
#: (View.ray_basis), eye (3,) m.
FrameView = namedtuple("FrameView", ("view_proj", "ray_basis", "eye"))

#: SIMD lanes of a large splat's row loop (float64 in 256-bit vectors).
LANES = 4

# Rows of the classify loop's per-point setup, (SETUP_ROWS, 64) float32: the
# centre (px), the inverse of the ellipse's 2x2 map, the depth slopes along
# its axes, its reach (px), the centre's depth step, and the offset of its
# box's first pixel centre from the centre (px).
SETUP_PX, SETUP_PY = 0, 1
SETUP_INV_00, SETUP_INV_01, SETUP_INV_10, SETUP_INV_11 = 2, 3, 4, 5
SETUP_SLOPE_U, SETUP_SLOPE_V = 6, 7
SETUP_REACH_X, SETUP_REACH_Y = 8, 9
SETUP_DEPTH_STEP = 10
SETUP_BOX_OX, SETUP_BOX_OY = 11, 12
SETUP_ROWS = 13
# Rows of its (BOX_ROWS, 64) int32 boxes: a medium splat's first pixel,
# columns and rows; a one-pixel splat's pixel and depth step.
BOX_FIRST, BOX_COLUMNS, BOX_ROWS_DRAWN, BOX_ONE_PIXEL, BOX_ONE_STEP = 0, 1, 2, 3, 4
BOX_ROWS = 5


@numba.njit(cache=True, fastmath=True, boundscheck=False, error_model="numpy")
def draw_large(keys, slot, soa, point, growth, setup, k, ray_basis, eye, scalars):
    """points_large.glsl for point `point` of soa (its axes grown by growth),
    with normals: every pixel of the ellipse's screen box (setup[:, k]'s
    centre and reach, as the classify loop linearised it, clipped to
    max_half) whose centre ray meets it, keyed at the hit's depth. Per
    pixel the ray test as there, with the ray's dot products stepped along
    the row."""
    w, h = scalars.width, scalars.height
    dist_bias, depth_scale, depth_offset = scalars.dist_bias, scalars.depth_scale, scalars.depth_offset
    max_half = scalars.max_half
    x, y, z = soa[0, point], soa[1, point], soa[2, point]
    ux, uy, uz = soa[3, point] * growth, soa[4, point] * growth, soa[5, point] * growth
    vx, vy, vz = soa[6, point] * growth, soa[7, point] * growth, soa[8, point] * growth
    px, py = float(setup[SETUP_PX, k]), float(setup[SETUP_PY, k])
    extx, exty = float(setup[SETUP_REACH_X, k]), float(setup[SETUP_REACH_Y, k])
    rb = ray_basis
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
        # it read. The span is padded to whole rows of LANES lanes (those past
        # x1 store nothing), so no pixel takes the loop's scalar remainder;
        # the keys have LANES - 1 slack entries past the frame for them to read.
        for xx in range(x0, x0 + ((max(x1 - x0, 0) + LANES - 1) & -LANES)):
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
            q = depth_q(r * (dist + 0.5 + dist_bias * dist), depth_scale, depth_offset)
            key = wide_key(q, slot)
            p = np.uint64(yy * w + xx)
            old = keys[p]
            keys[p] = key if meets & (e_u * e_u + e_v * e_v <= 1.0) & (d > 0.0) & (key > old) & (xx < x1) else old
        a_n += gy_n
        a_u += gy_u
        a_v += gy_v


@numba.njit(cache=True)
def draw_square(keys, slot, r, px, py, d0, scalars):
    """points_large.glsl without normals: a facing square of half side r
    (m) at centre px, py and view depth d0, at least the pixel the point is
    in, keyed at its centre's depth."""
    w, h = scalars.width, scalars.height
    splat_k, dist_bias, max_half = scalars.splat_k, scalars.dist_bias, scalars.max_half
    depth_scale, depth_offset = scalars.depth_scale, scalars.depth_offset
    half = 0.5 * min(max(np.floor(splat_k * r / d0 + 0.5), 1.0), 2.0 * max_half)
    lox, loy = max(int(np.ceil(px - half - 0.5)), 0), max(int(np.ceil(py - half - 0.5)), 0)
    hix, hiy = min(int(np.floor(px + half - 0.5)) + 1, w), min(int(np.floor(py + half - 0.5)) + 1, h)
    fx, fy = int(np.floor(px)), int(np.floor(py))
    lox, loy = max(min(lox, fx), 0), max(min(loy, fy), 0)
    hix, hiy = min(max(hix, fx + 1), w), min(max(hiy, fy + 1), h)
    for yy in range(loy, hiy):
        for xx in range(lox, hix):
            ox, oy = xx + 0.5 - px, yy + 0.5 - py
            q = biased_key_q(d0, np.sqrt(ox * ox + oy * oy), dist_bias, depth_scale, depth_offset)
            store_key(keys, yy * w + xx, q, slot)


@numba.njit(cache=True, inline="always")
def draw_pixel(keys, slot, px, py, q0, scalars):
    """points_fast.glsl's fast path: the pixel the centre px, py is in, at
    depth step q0 (log2 depth, scaled) lengthened by the distance bias."""
    w, h, dist_bias, depth_scale = scalars.width, scalars.height, scalars.dist_bias, scalars.depth_scale
    ix, iy = int(np.floor(px)), int(np.floor(py))
    if 0 <= ix < w and 0 <= iy < h:
        ox, oy = ix + 0.5 - px, iy + 0.5 - py
        dist = np.sqrt(ox * ox + oy * oy)
        store_key(keys, iy * w + ix, linear_key_q(q0, dist_bias * dist / (dist + 0.5), depth_scale), slot)


@numba.njit(cache=True, inline="always")
def draw_medium(keys, slot, setup, box, k, scalars):
    """points_fast.glsl's medium splat of the classify loop's point k: the
    pixels of its box (box[:, k]: cols x rows from pixel p0, whose centre is
    setup's box offset from the point's; the classify loop clipped it)
    whose centres map into the unit disc by the inverse (a00 a01; a10 a11)
    of its ellipse's 2x2 map, the depth linearised by its slopes wgu, wgv."""
    w, dist_bias, depth_scale = scalars.width, scalars.dist_bias, scalars.depth_scale
    p0, cols, rows = box[BOX_FIRST, k], box[BOX_COLUMNS, k], box[BOX_ROWS_DRAWN, k]
    ox0, oy0 = float(setup[SETUP_BOX_OX, k]), float(setup[SETUP_BOX_OY, k])
    q0 = float(setup[SETUP_DEPTH_STEP, k])
    a00, a01 = float(setup[SETUP_INV_00, k]), float(setup[SETUP_INV_01, k])
    a10, a11 = float(setup[SETUP_INV_10, k]), float(setup[SETUP_INV_11, k])
    wgu, wgv = float(setup[SETUP_SLOPE_U, k]), float(setup[SETUP_SLOPE_V, k])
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
            store_key(keys, row + c, linear_key_q(q0, e, depth_scale), slot)

