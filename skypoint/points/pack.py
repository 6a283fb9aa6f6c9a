"""The point renderers' packing (pure numpy and compiled loops, no GL): the
points' GPU layout (RGB9E5 colours, half-float surfels), the sky's cube map
faces, and each frame's work list of blocks. The single-pass key
(shaders/points_key.glsl): 12 bits of log depth over a 20-bit slot, the
point's rank among the points drawn this frame, which the frame hands out in
blocks of BLOCK_POINTS (a block: a run of one chunk's points, blocks[slot >> 6]).
"""
from __future__ import annotations

import numpy as np

from skypoint.jit import numba
from skypoint.points.cloud import BUILD_BLOCK, PointCloud

#: Depth steps of the single-pass key, points per block, and the slots it
#: tells apart: a frame drawing more falls back to the two-pass key (over the
#: same LOD prefixes).
PACKED_DEPTH_STEPS = 4095
BLOCK_POINTS = 64
PACKED_MAX_SLOTS = 1 << 20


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


def frame_blocks(first: np.ndarray, count: np.ndarray, drawn: np.ndarray, group_slots: int) -> np.ndarray:
    """The single pass's work: (b, 2) uint32 blocks [first point, points |
    half-float surfel growth << 16] of <= BLOCK_POINTS points each, covering
    the first drawn[c] of the count[c] points from first[c] of each chunk c
    (the prefix LOD keeps); the growth sqrt(count / drawn) keeps the drawn
    surfels' area the chunk's. Padded with empty blocks to whole workgroups
    of group_slots slots (a multiple of BLOCK_POINTS); slot s is point
    blocks[s >> 6].x + (s & 63)."""
    drawn = np.asarray(drawn, np.int64)
    total = int((-(-drawn // BLOCK_POINTS)).sum())
    per_group = group_slots // BLOCK_POINTS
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
