"""The cpu method's resolve of DISPLAY frames (points_resolve.glsl's packed
resolve and double crack fill, as compiled loops): each covered pixel its
winner's colour, the sky (a cube map) behind, cracks filled from their
neighbours, in 8-bit sRGB by tables. Display frames equal the GL resolve's
to one 8-bit level (tests/gl/test_points_render.py); on llvmpipe these loops
beat the fullscreen pass and the fill's dispatches (docs/playback.md#cpu-rasteriser).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from skypoint.jit import numba
from skypoint.points.cpu_colour import ENTRY_LOOPS as COLOUR_LOOPS
from skypoint.points.cpu_colour import rgb9e5_decode, rgba_word, sky_cube_rgb, srgb8, srgb_lut, srgb_lut_word
from skypoint.points.cpu_keys import depth_step, winner

#: The points' colours: blocks (frame_blocks: slot -> point), colour (n,)
#: uint32 RGB9E5, srgb (n,) uint32 RGBA words at the frame's exposure (srgb_colours).
PointColours = namedtuple("PointColours", ("blocks", "colour", "srgb"))
#: The sky behind the points: cube (6 f f 3,) float32 faces flattened
#: (sky_cube), faces f, srgb_lut (srgb_table), ray_basis (3, 3) float64.
SkyLookup = namedtuple("SkyLookup", ("cube", "faces", "srgb_lut", "ray_basis"))
#: A display frame in one of two layouts (_put: the one with rows):
#: words (h, w) uint32 RGBA bottom row first, or rgb (h, w, 3) uint8 top row first.
DisplayImage = namedtuple("DisplayImage", ("words", "rgb"))
#: The crack candidates: columns (h, w) int32, row y's in columns[y, :count[y]].
CrackList = namedtuple("CrackList", ("columns", "count"))
#: The crack fill's rule: min_neighbours covered of 8, and the depth
#: tolerance in key steps (crack_fill).
CrackFill = namedtuple("CrackFill", ("min_neighbours", "log_tolerance"))


@numba.njit(cache=True)
def _fill(keys, points, exposure, size, p, fill, out_rgb):
    """points_resolve.glsl's fill of empty pixel p of a (w, h) frame: whether
    it is a crack (at least fill.min_neighbours of its 8 neighbours covered),
    its value (the mean of the neighbours within fill.log_tolerance, in key
    steps, of the nearest) into out_rgb, and the nearest neighbour's key (the
    first in scan order at the least depth step). The key's depth step stands
    for its depth bucket: both are monotone in the depth, so the comparisons
    are the same."""
    w, h = size
    blocks, colour = points.blocks, points.colour
    fill_min, log_tol = fill.min_neighbours, fill.log_tolerance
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
            q = depth_step(k)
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
            if k == 0 or depth_step(k) - nearest_q > log_tol:
                continue
            cr, cg, cb = rgb9e5_decode(colour[winner(k, blocks)])
            r, g, b, m = r + cr, g + cg, b + cb, m + 1.0
    out_rgb[0], out_rgb[1], out_rgb[2] = r / m * exposure, g / m * exposure, b / m * exposure
    return True, nearest_key


@numba.njit(cache=True, inline="always")
def _put(words, rgb, h, x, y, word):
    """Pixel x, y (row 0 = top) of a DisplayImage (words, rgb), RGBA word
    `word`: into its rgb bytes, top row first, where it has rows (a frame
    read back), else into its words, bottom row first (a GL texture's)."""
    if rgb.shape[0]:
        rgb[y, x, 0] = np.uint8(word & np.uint32(0xFF))
        rgb[y, x, 1] = np.uint8((word >> np.uint32(8)) & np.uint32(0xFF))
        rgb[y, x, 2] = np.uint8((word >> np.uint32(16)) & np.uint32(0xFF))
    else:
        words[h - 1 - y, x] = word


@numba.njit(cache=True, inline="always")
def _frame_size(image):
    """(h, w) of a DisplayImage (_put: the layout with rows)."""
    return max(image.words.shape[0], image.rgb.shape[0]), max(image.words.shape[1], image.rgb.shape[1])


@numba.njit(parallel=True, cache=True, fastmath=True, boundscheck=False)
def _resolve_rows(keys, points, exposure, sky, image, cracks, n_threads):
    """Covered pixels show their winner's colour (points.srgb), empty ones
    the sky (a SkyLookup); an empty one with a covered edge neighbour is a
    crack candidate: row y's columns into cracks.columns[y, :cracks.count[y]],
    in order, with no pass over the whole frame to list them. Into the
    DisplayImage `image`. The rows are dealt out to the n_threads threads in
    turn, as the sky, whose pixels cost most, is a band. A row's sky pixels
    are listed as it goes and their sky taken after, in SIMD lanes."""
    h, w = _frame_size(image)
    blocks, srgb = points.blocks, points.srgb
    flat, faces, lut, rb = sky.cube, sky.faces, sky.srgb_lut, sky.ray_basis
    row_cracks, row_count = cracks.columns, cracks.count
    # the image's arrays on their own: a parallel loop's writes through a
    # tuple of arrays are lost (numba's parfors)
    words, rgb = image.words, image.rgb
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
                    _put(words, rgb, h, x, y, srgb[winner(k, blocks)])
                    continue
                sky_x[m] = x
                m += 1
                ax, bx, ay, by = max(x - 1, 0), min(x + 1, w - 1), max(y - 1, 0), min(y + 1, h - 1)
                row_cracks[y, n] = x
                n += (keys[y * w + ax] | keys[y * w + bx] | keys[ay * w + x] | keys[by * w + x]) != 0
            row_count[y] = n
            for j in range(m):
                ndx = (sky_x[j] + 0.5) / w * 2.0 - 1.0
                r, g, b = sky_cube_rgb(flat, faces, ndx * rb[0, 0] + ndy * rb[1, 0] + rb[2, 0],
                                       ndx * rb[0, 1] + ndy * rb[1, 1] + rb[2, 1],
                                       ndx * rb[0, 2] + ndy * rb[1, 2] + rb[2, 2])
                sky_word[j] = srgb_lut_word(lut, r * exposure, g * exposure, b * exposure)
            for j in range(m):
                _put(words, rgb, h, sky_x[j], y, sky_word[j])


@numba.njit(cache=True)
def _fill_cracks(keys, points, exposure, image, cracks, fill):
    """The fill pass, twice (points_resolve.glsl's stages 1-3): fill the
    candidates (_resolve_rows' CrackList, in scan order), give each filled
    one its nearest neighbour's key, fill the ones still empty from those.
    Into the DisplayImage `image`, as _resolve_rows."""
    h, w = _frame_size(image)
    row_cracks, row_count = cracks.columns, cracks.count
    pixels = np.empty(row_count.sum(), np.int64)
    n = 0
    for y in range(h):
        for i in range(row_count[y]):
            pixels[n] = y * w + row_cracks[y, i]
            n += 1
    mean = np.empty(3)
    taken = np.zeros(len(pixels), np.uint64)
    for stage in range(2):
        for j in range(len(pixels)):
            p = pixels[j]
            if stage == 1 and keys[p] != 0:
                continue  # filled by the first
            filled, key = _fill(keys, points, exposure, (w, h), p, fill, mean)
            if filled:
                word = rgba_word(srgb8(mean[0]), srgb8(mean[1]), srgb8(mean[2]))
                _put(image.words, image.rgb, h, p % w, p // w, word)
                taken[j] = key
        if stage == 0:
            for j in range(len(pixels)):
                if taken[j] != 0:
                    keys[pixels[j]] = taken[j]


#: The compiled loops a first display frame runs (skypoint.points.cpu.needs_compiling).
ENTRY_LOOPS = (_resolve_rows, _fill_cracks, *COLOUR_LOOPS)


def crack_fill(fill_min: int, depth_tol: float, depth_scale: float) -> CrackFill:
    """The CrackFill of at least fill_min covered neighbours and the relative
    depth tolerance depth_tol (the shader's DEPTH_TOL) in key steps
    (depth_scale per octave)."""
    # the shader compares bucket depths d_k > d_nearest (1 + tol): here key
    # steps, q_k - q_nearest > log2(1 + tol) depth_scale
    return CrackFill(int(fill_min), float(np.log2(1.0 + depth_tol) * depth_scale))


def resolve_srgb(keys: np.ndarray, points: PointColours, exposure: float, cube: np.ndarray,
                 ray_basis: np.ndarray, size: tuple[int, int], fill: CrackFill, top_rgb: bool = False) -> np.ndarray:
    """(h, w, 4) uint8 sRGB frame (alpha 255; bottom row first, as GL's
    textures), or with top_rgb the (h, w, 3) frame top row first (as read
    back: written so, not flipped after), of the wide keys (w h,) uint64
    (cpu_keys), which the crack fill's second round overwrites (its fills
    take their nearest neighbour's key): points_resolve.glsl's packed
    DISPLAY resolve and fill pass. cube: (6, f, f, 3) float32 sky faces
    (sky_cube); ray_basis: View.ray_basis; fill: crack_fill's."""
    w, h = size
    # the frame's array, and an empty one of the other layout (_put)
    image = DisplayImage(np.empty((0 if top_rgb else h, w), np.uint32), np.empty((h if top_rgb else 0, w, 3), np.uint8))
    # only the candidates' entries are written
    cracks = CrackList(np.empty((h, w), np.int32), np.empty(h, np.int64))
    sky = SkyLookup(cube.reshape(-1), cube.shape[1], srgb_lut(), np.asarray(ray_basis, np.float64).reshape(3, 3))
    _resolve_rows(keys, points, float(exposure), sky, image, cracks, numba.get_num_threads())
    _fill_cracks(keys, points, float(exposure), image, cracks, fill)
    return image.rgb if top_rgb else image.words.view(np.uint8).reshape(h, w, 4)
