"""Checks on the points the light engines are asked about: one clear message
naming the file (when there is one) and the problem."""
from __future__ import annotations

import numpy as np

from skypoint.errors import InputError
from skypoint.light.result import LodInputs


def check_points(points, normals, source: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) float64 points and unit normals; InputError on bad shapes, NaN, zero normals."""
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    for name, a in (("points", p), ("normals", n)):
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"'{name}' must have shape (N, 3), got {a.shape}", source)
    if len(p) != len(n):
        raise InputError(f"'points' has {len(p)} rows but 'normals' has {len(n)}", source)
    for name, a in (("points", p), ("normals", n)):
        bad = ~np.all(np.isfinite(a), axis=1)
        if bad.any():
            raise InputError(f"{int(bad.sum())} rows of '{name}' are NaN or infinite (first: row {int(np.argmax(bad))})",
                             source)
    length = np.linalg.norm(n, axis=1)
    zero = length < 1e-9
    if zero.any():
        raise InputError(f"{int(zero.sum())} normals have zero length (first: row {int(np.argmax(zero))})", source)
    return p, n / length[:, None]


def check_lod(lod: LodInputs | None, count: int, source: str | None = None) -> LodInputs | None:
    """LodInputs with float64 (N,) arrays; InputError on wrong length, NaN, negative values."""
    if lod is None:
        return None
    out = {}
    for name in ("distance", "footprint", "cos_view"):
        a = np.asarray(getattr(lod, name), dtype=np.float64).reshape(-1)
        if len(a) != count:
            raise InputError(f"'{name}' has {len(a)} values but there are {count} points", source)
        bad = ~np.isfinite(a) | (a < 0)
        if bad.any():
            raise InputError(f"{int(bad.sum())} values of '{name}' are NaN, infinite or negative "
                             f"(first: row {int(np.argmax(bad))})", source)
        out[name] = a
    return LodInputs(**out)
