"""Level of detail for sky elements (paper §3.3), pure numpy.

For a point p with unshadowed element contributions E_i, sorted from largest,
keeping the top j leaves R_p(j) = E_all - E_j. The on-screen error estimate is

    R_sp(j) = alpha * R_p(j) * M_p / d_p^2      (lux x pixels)

with alpha = 1 / Omega_pixel (sr^-1), M_p = footprint * cos_view (m^2, the
point's area projected towards the viewer at its nearest approach) and d_p
that nearest distance (m): M_p / d_p^2 is the solid angle the point subtends,
so alpha * M_p / d_p^2 is its size in screen pixels and R_sp is its lux error
summed over the pixels it covers. The smallest j with R_sp(j) < mu is kept
(j_p); the residual R_p(j_p) is added back as ambient light.

Each point sorts its own E_i (numpy's vectorised row sort is cheaper than
sharing an order per normal cell, and exact).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.light.result import LodInputs


@dataclass(frozen=True)
class LodPlan:
    """Which elements to evaluate at each of N points.

    threshold: (N,) float32 an element i is evaluated at p iff E_i(p) >= threshold[p]
        and E_i(p) > 0 (the j_p largest; 0 means every contributing element).
    used: (N,) int32 j_p, the number of elements evaluated.
    """

    threshold: np.ndarray
    used: np.ndarray


def octahedral_cell(normals: np.ndarray, bins: int = defaults.LOD_NORMAL_BINS) -> np.ndarray:
    """(N,) int64 octahedral cell index (0 .. bins^2-1) of unit normals (N, 3)."""
    n = normals / np.maximum(np.abs(normals).sum(axis=1, keepdims=True), 1e-30)
    x, y, z = n[:, 0], n[:, 1], n[:, 2]
    fx = np.where(z < 0, (1 - np.abs(y)) * np.sign(x + 1e-30), x)
    fy = np.where(z < 0, (1 - np.abs(x)) * np.sign(y + 1e-30), y)
    ix = np.clip(((fx + 1) * 0.5 * bins).astype(np.int64), 0, bins - 1)
    iy = np.clip(((fy + 1) * 0.5 * bins).astype(np.int64), 0, bins - 1)
    return iy * bins + ix


def screen_weight(lod: LodInputs, alpha: float) -> np.ndarray:
    """(N,) alpha * M_p / d_p^2: the point's size on screen in pixels."""
    d2 = np.maximum(np.asarray(lod.distance, np.float64), 1e-6) ** 2
    m = np.asarray(lod.footprint, np.float64) * np.abs(np.asarray(lod.cos_view, np.float64))
    return alpha * m / d2


def plan_lod(unshadowed: np.ndarray, normals: np.ndarray, weight: np.ndarray | None,
             mu: float, min_elements: int = defaults.LOD_MIN_ELEMENTS) -> LodPlan:
    """Choose j_p per point.

    unshadowed: (N, n) float32 E_i (lux); normals: (N, 3) unit (unused, kept for
    the interface); weight: (N,) alpha*M_p/d_p^2 from screen_weight, or None for
    no LOD (every element with E_i > 0 is evaluated); mu: the error bound in
    lux x pixels; min_elements: j_p is at least this (while that many E_i > 0).

    Each point's E_i are sorted ascending (a vectorised row sort, ~1 ns per
    entry): the running sum of the smallest k is the residual of keeping the
    other n - k, so j_p = n - (number of running sums below mu / weight), and
    the threshold is the smallest kept E_i.
    """
    positive = unshadowed > 0.0
    n_pos = positive.sum(axis=1).astype(np.int32)
    if weight is None:
        return LodPlan(np.zeros(len(unshadowed), np.float32), n_pos)
    n_el = unshadowed.shape[1]
    allowed = (mu / np.maximum(np.asarray(weight, np.float64), 1e-30)).astype(np.float32)
    es = np.sort(unshadowed, axis=1)                           # ascending
    run = np.cumsum(es, axis=1)                                # residual of dropping the k smallest
    dropped = (run < allowed[:, None]).sum(axis=1)             # largest k with R < allowed
    j = np.maximum(n_el - dropped, np.minimum(min_elements, n_pos))
    j = np.minimum(j, n_pos)
    rows = np.arange(len(es))
    thr = es[rows, np.clip(n_el - j, 0, n_el - 1)]
    thr = np.where(j == 0, np.inf, np.maximum(thr, np.float32(1e-30))).astype(np.float32)
    # ties at the threshold are all evaluated
    used = np.where(j == 0, 0, (unshadowed >= thr[:, None]).sum(axis=1)).astype(np.int32)
    return LodPlan(thr, used)


def default_mu(elements, sun, ambient: str = "scaled") -> float:
    """Default mu (lux x pixels): a fraction of the exposure white, the unshadowed
    horizontal sky + sun lux that tonemap maps to 0.8. The fraction depends on how
    well the residual is estimated: LOD_MU_CELLS_WHITE_FRACTION with coarse-cell
    visibility ("cells"), LOD_MU_WHITE_FRACTION for the ambient residuals."""
    white = float(np.maximum(elements.directions[:, 2], 0.0) @ elements.energy)
    if sun is not None:
        white += max(0.0, sun.direct_normal_illuminance * float(sun.direction[2]))
    frac = defaults.LOD_MU_CELLS_WHITE_FRACTION if ambient == "cells" else defaults.LOD_MU_WHITE_FRACTION
    return frac * white
