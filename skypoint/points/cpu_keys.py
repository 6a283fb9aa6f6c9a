"""The cpu method's depth keys (skypoint.points.cpu): bit casts, the log2
series of the hot loops, the wide keys (12-bit depth step over a 32-bit
slot) and their decoding, and the conversion to the shader's packed keys.

The keys equal shaders/points_key.glsl's where the float arithmetic agrees (a
depth within rounding of a step's edge may land one step off).
"""
from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import intrinsic

from skypoint.jit import numba

#: The cpu keys: the shader's 12-bit depth step over a 32-bit slot (not 20),
#: complemented within 44 bits in a uint64; 0 is an empty pixel. wide_to_packed
#: turns them into the shader's 32-bit keys (linear frames' GL resolve).
WIDE_MAX = (1 << 44) - 1
#: Slots (points drawn in a frame) the cpu method's keys can tell apart.
WIDE_MAX_SLOTS = 1 << 32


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
def fast_log2_f32(x):
    """fast_log2 in float32, for the classify loop's SIMD lanes (8 where float64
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
def fast_log2(x):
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
def wide_key(q, slot):
    """The complemented key of quantised depth q and slot: the shader's key
    with a 32-bit slot (WIDE_MAX), so a frame may draw more than its 2^20
    points."""
    # in int64, then unsigned: numba widens mixed unsigned arithmetic, and a
    # widened complement would compare above every stored key
    return np.uint64(WIDE_MAX - ((np.int64(q) << 32) | np.int64(slot)))


@numba.njit(cache=True, inline="always")
def store_key(keys, p, q, slot):
    """atomicMax of wide_key(q, slot) at pixel p."""
    key = wide_key(q, slot)
    # stored whether or not it wins (a select, not a branch): which point wins
    # a pixel is data, and a branch on it would mispredict
    old = keys[p]
    keys[p] = key if key > old else old


@numba.njit(cache=True, inline="always")
def depth_q(biased, depth_scale, depth_offset):
    """points_key.glsl's depth step (before truncation) of a depth already
    lengthened by the distance bias."""
    return min(max(fast_log2(biased) * depth_scale + depth_offset, 0.0), 4094.0)


@numba.njit(cache=True, inline="always")
def biased_key_q(d, dist, dist_bias, depth_scale, depth_offset):
    """points_key.glsl's point_key depth step (before truncation)."""
    return depth_q(d * (1.0 + dist_bias * dist / (dist + 0.5)), depth_scale, depth_offset)


@numba.njit(cache=True, inline="always")
def linear_key_q(q0, e, depth_scale):
    """points_fast.glsl's depth step of a pixel whose depth is the centre's
    (step q0) times 1 + e: log2(1 + e) to second order (e < 5 %)."""
    return min(max(q0 + depth_scale * 1.4426950 * (e - 0.5 * e * e), 0.0), 4094.0)


@numba.njit(cache=True, inline="always")
def winner(k, blocks):
    """Index of the point holding stored (complemented) key k."""
    slot = (np.uint64(WIDE_MAX) - k) & np.uint64(0xFFFFFFFF)
    return blocks[slot >> np.uint64(6), 0] + (slot & np.uint64(63))


@numba.njit(cache=True, inline="always")
def depth_step(k):
    """The depth step (12 bits) of stored wide key k != 0."""
    return int((np.uint64(WIDE_MAX) - k) >> np.uint64(32))



def wide_to_packed(keys: np.ndarray) -> np.ndarray:
    """(m,) uint32 keys of the shader's packing (points_key.glsl: 12-bit depth
    step over a 20-bit slot, complemented) of the cpu method's wide keys, for
    the GL resolve of linear frames; the frame's slots must be < 2^20."""
    k = np.asarray(keys, np.uint64)
    inner = np.uint64(WIDE_MAX) - k  # (step << 32) | slot where covered
    packed = ((inner >> np.uint64(32)) << np.uint64(20)) | (inner & np.uint64(0xFFFFF))
    return np.where(k == 0, np.uint32(0), (np.uint64(0xFFFFFFFF) - packed).astype(np.uint32))
