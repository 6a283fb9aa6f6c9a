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

Points whose normals fall in one octahedral cell share one element order
(sorting is O(n log n) per order, not per point); their own E_i still set j_p.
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

    unshadowed: (N, n) float32 E_i (lux); normals: (N, 3) unit; weight: (N,)
    alpha*M_p/d_p^2 from screen_weight, or None for no LOD (every element with
    E_i > 0 is evaluated); mu: the error bound in lux x pixels; min_elements:
    j_p is at least this (so the ambient residual can be scaled by a measured
    visible fraction; the paper's rule alone may keep none for a far point).
    """
    positive = unshadowed > 0.0
    if weight is None:
        return LodPlan(np.zeros(len(unshadowed), np.float32), positive.sum(axis=1).astype(np.int32))
    n_el = unshadowed.shape[1]
    # residual allowed at each point: R_p(j) < mu / weight
    allowed = mu / np.maximum(weight, 1e-30)
    threshold = np.zeros(len(unshadowed), np.float32)
    used = np.zeros(len(unshadowed), np.int32)
    cells = octahedral_cell(normals)
    order_cells = np.argsort(cells, kind="stable")
    bounds = np.flatnonzero(np.diff(cells[order_cells])) + 1
    for idx in np.split(order_cells, bounds):
        e = unshadowed[idx]
        order = np.argsort(-e.mean(axis=0), kind="stable")   # shared element order of this cell
        es = e[:, order]
        total = es.sum(axis=1, dtype=np.float64)
        kept = np.cumsum(es, axis=1, dtype=np.float64)
        residual = total[:, None] - kept                     # R_p(j) for j = 1..n
        # j_p = 1 + number of j in 1..n-1 with R_p(j) >= allowed; 0 if E_all < allowed
        j = (residual[:, :-1] >= allowed[idx, None]).sum(axis=1) + 1
        j = np.where(total < allowed[idx], 0, j)
        j = np.minimum(np.maximum(j, min_elements), (es > 0).sum(axis=1))
        # threshold = the smallest E among the first j in the shared order, so the
        # evaluated set {E_i >= thr} holds those j (the same set when the cell's
        # order matches the point's own, a few more otherwise): R_sp < mu holds
        jj = np.clip(j - 1, 0, n_el - 1)
        thr = np.minimum.accumulate(es, axis=1)[np.arange(len(idx)), jj]
        thr = np.where(j == 0, np.inf, np.maximum(thr, np.float32(1e-30)))
        threshold[idx] = thr
        used[idx] = np.where(j == 0, 0, ((e >= thr[:, None]) & (e > 0)).sum(axis=1))
    return LodPlan(threshold, used)


def default_mu(elements, sun) -> float:
    """Default mu (lux x pixels): LOD_MU_WHITE_FRACTION of the exposure white,
    the unshadowed horizontal sky + sun lux that tonemap maps to 0.8."""
    white = float(np.maximum(elements.directions[:, 2], 0.0) @ elements.energy)
    if sun is not None:
        white += max(0.0, sun.direct_normal_illuminance * float(sun.direction[2]))
    return defaults.LOD_MU_WHITE_FRACTION * white
