"""The cpu method's single pass (paper §4.3 playback): every slot of a
frame's blocks into its thread's row of wide keys, as shaders/points_fast.glsl
and points_large.glsl key them (the splats: cpu_draw).
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba
from skypoint.points.cpu_draw import (BOX_COLUMNS, BOX_FIRST, BOX_ONE_PIXEL, BOX_ONE_STEP, BOX_ROWS,
                                      BOX_ROWS_DRAWN, SETUP_BOX_OX, SETUP_BOX_OY, SETUP_DEPTH_STEP, SETUP_INV_00,
                                      SETUP_INV_01, SETUP_INV_10, SETUP_INV_11, SETUP_PX, SETUP_PY,
                                      SETUP_REACH_X, SETUP_REACH_Y, SETUP_ROWS, SETUP_SLOPE_U, SETUP_SLOPE_V,
                                      draw_large, draw_medium, draw_pixel, draw_square)
from skypoint.points.cpu_keys import fast_log2, fast_log2_f32, store_key

#: Blocks a thread takes in a row before the next thread's turn: near
#: chunks (large splats) come in runs, and this spreads them over the threads.
STRIPE = 16


@numba.njit(parallel=True, cache=True, fastmath=True, boundscheck=False)
def splat(blocks, growth, soa, view, scalars, keys):
    """Every slot of the frame's blocks (frame_blocks; growth: each block's
    surfel growth, float64) into its thread's row of keys (T, w h) (cleared
    here): points_fast.glsl's fast and medium splats, the large ones as
    points_large.glsl. soa: (9, n) float32 x, y, z, U, V (with normals) or
    (4, n) x, y, z and the square's half side (without); view: FrameView,
    scalars: FrameScalars.

    With normals a block takes two loops: the first classifies each point
    and sets up its splat without branches (skipped: 0, one pixel: 1,
    medium: 2, large: 3), the second draws (no per-point branch). The first
    is float32 in SIMD lanes and also takes each point's depth step and the
    key of a splat that covers one pixel, so the second only stores those
    and draws the medium and large ones. A medium splat whose box holds no
    pixel centre is skipped."""
    w, h = scalars.width, scalars.height
    focal, splat_k, min_facing = scalars.focal, scalars.splat_k, scalars.min_facing
    fast_px, medium_px, dist_bias = scalars.fast_px, scalars.medium_px, scalars.dist_bias
    depth_scale, depth_offset = scalars.depth_scale, scalars.depth_offset
    max_half, has_normal = scalars.max_half, scalars.has_normal
    vp, rb, eye = view.view_proj, view.ray_basis, view.eye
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
        setup = np.empty((SETUP_ROWS, 64), np.float32)
        # a medium splat's first pixel, columns, rows; a one-pixel splat's pixel and depth step
        box = np.empty((BOX_ROWS, 64), np.int32)
        kind = np.empty(64, np.int32)
        order = np.empty(64, np.int32)
        ones = np.empty(64, np.int32)
        for stripe in range(t * STRIPE, n_blocks, n_threads * STRIPE):
            for block in range(stripe, min(stripe + STRIPE, n_blocks)):
                first, count, block_growth = blocks[block, 0], blocks[block, 1] & 0xFFFF, growth[block]
                if not has_normal:
                    for k in range(count):
                        i, slot = first + k, block * 64 + k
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
                        r = soa[3, i] * block_growth
                        if splat_k * r < 1.5 * d:  # the square rounds to 1 px
                            draw_pixel(out, slot, px, py, fast_log2(d) * depth_scale + depth_offset, scalars)
                        else:
                            draw_square(out, slot, r, px, py, d, scalars)
                    continue
                g32 = np.float32(block_growth)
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
                    setup[SETUP_PX, k], setup[SETUP_PY, k] = px, py
                    setup[SETUP_INV_00, k], setup[SETUP_INV_01, k] = dvy * inv_det, -dvx * inv_det
                    setup[SETUP_INV_10, k], setup[SETUP_INV_11, k] = -duy * inv_det, dux * inv_det
                    setup[SETUP_SLOPE_U, k], setup[SETUP_SLOPE_V, k] = cuw * inv_d, cvw * inv_d
                    reach_x, reach_y = np.sqrt(ext2x), np.sqrt(ext2y)
                    setup[SETUP_REACH_X, k], setup[SETUP_REACH_Y, k] = reach_x, reach_y
                    setup[SETUP_DEPTH_STEP, k] = fast_log2_f32(d) * dscale32 + doff32  # the centre's depth step
                    # a medium splat's box, clipped to the frame (clamped first: no
                    # out-of-range conversions in the lanes of other kinds)
                    lox = min(max(np.ceil(px - reach_x - half), zero), wf)
                    loy = min(max(np.ceil(py - reach_y - half), zero), hf)
                    hix = min(max(np.floor(px + reach_x - half), -one), wf - one)
                    hiy = min(max(np.floor(py + reach_y - half), -one), hf - one)
                    setup[SETUP_BOX_OX, k], setup[SETUP_BOX_OY, k] = lox + half - px, loy + half - py
                    box[BOX_FIRST, k] = np.int32(loy) * np.int32(w) + np.int32(lox)
                    box[BOX_COLUMNS, k] = max(np.int32(hix - lox + one), np.int32(0))
                    box[BOX_ROWS_DRAWN, k] = max(np.int32(hiy - loy + one), np.int32(0))
                    # one pixel's key here, in the lanes: a fast point's (the pixel its
                    # centre is in) or a medium splat's whose box is one pixel (if its
                    # centre is in the ellipse). The depth step as linear_key_q: the
                    # centre's step split into whole and fraction (exact) so the sum
                    # keeps float64's precision where it matters, at the step's edge
                    fx = min(max(np.floor(px), -one), wf)
                    fy = min(max(np.floor(py), -one), hf)
                    sx, sy = (fx, fy) if one_px else (lox, loy)
                    ox, oy = sx + half - px, sy + half - py
                    ea, eb = setup[SETUP_INV_00, k] * ox + setup[SETUP_INV_01, k] * oy, setup[SETUP_INV_10, k] * ox + setup[SETUP_INV_11, k] * oy
                    dist = np.sqrt(ox * ox + oy * oy)
                    lengthen = bias32 * dist / (dist + half)
                    e = lengthen if one_px else (one + ea * setup[SETUP_SLOPE_U, k] + eb * setup[SETUP_SLOPE_V, k]) * (one + lengthen) - one
                    q0 = setup[SETUP_DEPTH_STEP, k]
                    whole = np.floor(q0)
                    step = min(max(whole + np.floor((q0 - whole) + kscale32 * (e - half * e * e)), zero), f32(4094.0))
                    box[BOX_ONE_PIXEL, k] = np.int32(sy) * np.int32(w) + np.int32(sx)
                    box[BOX_ONE_STEP, k] = np.int32(step)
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
                    store_key(out, box[BOX_ONE_PIXEL, k], box[BOX_ONE_STEP, k], block * 64 + k)
                # the draws in float64 (the keys' depth steps are the shader's to ~1e-9)
                for j in range(n_draw):
                    k = order[j]
                    if kind[k] == 3:
                        draw_large(out, block * 64 + k, soa, first + k, block_growth, setup, k, rb, eye, scalars)
                    else:
                        draw_medium(out, block * 64 + k, setup, box, k, scalars)
