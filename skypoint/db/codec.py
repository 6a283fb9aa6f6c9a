"""Column encodings of the point store: how one numpy column becomes one blob.

A blob is the column's little-endian bytes, byte-shuffled (all first bytes of
the values, then all second bytes, ...: neighbouring pixels share triangles,
albedos and nearly equal floats, so the shuffled high bytes form long runs) and
zlib-compressed when that saves at least COMPRESS_MIN_SAVING of the size.
Normals are octahedral-encoded as two int16 (4 B, ~1e-4 rad error).
"""
from __future__ import annotations

import zlib

import numpy as np

from skypoint import defaults
from skypoint.errors import DatabaseError

CODECS = ("raw", "shuffle-zlib")


def encode_column(values: np.ndarray) -> tuple[str, bytes]:
    """(codec, blob) of a C-contiguous little-endian array (any shape)."""
    a = np.ascontiguousarray(values)
    raw = a.tobytes()
    size = a.dtype.itemsize
    if a.size == 0:
        return "raw", raw
    shuffled = np.frombuffer(raw, np.uint8).reshape(-1, size).T.tobytes() if size > 1 else raw
    packed = zlib.compress(shuffled, defaults.DATABASE.compress_level)
    if len(packed) <= (1.0 - defaults.DATABASE.compress_min_saving) * len(raw):
        return "shuffle-zlib", packed
    return "raw", raw


def decode_column(codec: str, blob: bytes, dtype: str, n: int, width: int, where: str) -> np.ndarray:
    """The (n,) or (n, width) array of `dtype` stored in `blob`; DatabaseError
    naming `where` (the database file) if the blob is damaged."""
    dt = np.dtype(dtype)
    count = n * width
    try:
        if codec == "raw":
            data = bytes(blob)
        elif codec == "shuffle-zlib":
            data = zlib.decompress(blob)
            if dt.itemsize > 1 and len(data) == count * dt.itemsize:
                data = np.frombuffer(data, np.uint8).reshape(dt.itemsize, -1).T.tobytes()
        else:
            raise DatabaseError(f"unknown column codec '{codec}' (corrupt database?)", where)
    except zlib.error as exc:
        raise DatabaseError(f"a point chunk is corrupt ({exc})", where) from None
    if len(data) != count * dt.itemsize:
        raise DatabaseError(f"a point chunk is corrupt (expected {count * dt.itemsize} bytes, got {len(data)})", where)
    a = np.frombuffer(data, dt).copy()
    return a if width == 1 else a.reshape(n, width)


def octahedral_fold(normals: np.ndarray) -> np.ndarray:
    """(N, 3) unit vectors -> (N, 2) float64 octahedral coordinates in [-1, 1]
    (the lower hemisphere folded over the diagonals)."""
    n = np.asarray(normals, np.float64)
    n = n / np.maximum(np.abs(n).sum(axis=1, keepdims=True), 1e-300)
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    fx = np.where(z < 0, (1 - np.abs(y)) * np.where(x >= 0, 1.0, -1.0), x)
    fy = np.where(z < 0, (1 - np.abs(x)) * np.where(y >= 0, 1.0, -1.0), y)
    return np.clip(np.stack([fx, fy], axis=1), -1, 1)


def encode_octahedral(normals: np.ndarray) -> np.ndarray:
    """(N, 3) unit vectors -> (N, 2) int16 octahedral coordinates (snorm16)."""
    return np.round(octahedral_fold(normals) * 32767.0).astype(np.int16)


def decode_octahedral(oct16: np.ndarray) -> np.ndarray:
    """(N, 2) int16 -> (N, 3) float32 unit vectors; the same arithmetic as
    `unpackSnorm2x16` + decode in shaders/coverage.glsl."""
    f = np.clip(np.asarray(oct16, np.float32) / np.float32(32767.0), -1, 1)
    x, y = f[:, 0], f[:, 1]
    z = 1 - np.abs(x) - np.abs(y)
    t = np.maximum(-z, 0)
    x = x - np.where(x >= 0, t, -t)
    y = y - np.where(y >= 0, t, -t)
    v = np.stack([x, y, z], axis=1)
    return (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)
