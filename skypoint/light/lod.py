"""Level of detail for sky elements (paper §3.3), pure numpy.

For a point p with unshadowed element contributions E_i, sorted from largest,
keeping the top j leaves R_p(j) = E_all - E_j. The on-screen error estimate is

    R_sp(j) = alpha * R_p(j) * M_p / d_p^2      (lux x pixels)

with alpha = 1 / Omega_pixel (sr^-1), M_p = footprint * cos_view (m^2, the
point's area projected towards the viewer at its nearest approach) and d_p
that nearest distance (m): M_p / d_p^2 is the solid angle the point subtends,
so alpha * M_p / d_p^2 is its size in screen pixels and R_sp is its lux error
summed over the pixels it covers. The smallest j with R_sp(j) < mu is kept
(j_p); the residual R_p(j_p) is estimated by the engine's `residual`
estimator (skypoint/light/residual.py, docs/lod.md#residual). Points of one flat facet share their E_i,
so they share one sort; otherwise each point's positive E_i are planned in
compiled code (ray_kernels).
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


def screen_weight(lod: LodInputs, alpha: float) -> np.ndarray:
    """(N,) alpha * M_p / d_p^2: the point's size on screen in pixels."""
    d2 = np.maximum(np.asarray(lod.distance, np.float64), 1e-6) ** 2
    m = np.asarray(lod.footprint, np.float64) * np.abs(np.asarray(lod.cos_view, np.float64))
    return alpha * m / d2


def plan_lod(unshadowed: np.ndarray, normals: np.ndarray | None, weight: np.ndarray | None,
             mu: float, min_elements: int = defaults.LOD.min_elements, *, columns: bool = False) -> LodPlan:
    """Choose j_p per point.

    unshadowed: (N, n) float32 E_i (lux), or (n, N) with columns=True (the
    raycast backend's element-major layout); normals: unused, kept for the
    interface; weight: (N,) alpha*M_p/d_p^2 from screen_weight, or None for no
    LOD (every element with E_i > 0 is evaluated); mu: the error bound in
    lux x pixels; min_elements: j_p is at least this (while that many E_i > 0).

    Each point's positive E_i sorted ascending: the running sum of the
    smallest k is the residual of keeping the others, so j_p = n_pos - (number
    of running sums below mu / weight), and the threshold is the smallest kept
    E_i (ties kept). Compiled (skypoint/light/ray_kernels.py); a point whose
    allowance is under its smallest E_i skips the sort.
    """
    from skypoint.light.ray_kernels import plan_columns

    et = unshadowed if columns else unshadowed.T
    n_pts = et.shape[1]
    if weight is None:
        return LodPlan(np.zeros(n_pts, np.float32), (et > 0.0).sum(axis=0).astype(np.int32))
    allowed = _allowance(weight, mu)
    if normals is not None and n_pts:
        # points of one flat facet share their normal, hence their E_i and its order
        uniq, first, inverse = unique_rows(np.asarray(normals, np.float32))
        if len(uniq) * 8 <= n_pts:
            return plan_shared(np.asarray(et[:, first], np.float32).T, inverse.ravel(), allowed, min_elements)
    thr, used = plan_columns(np.asarray(et, np.float32), allowed, min_elements)
    return LodPlan(thr, used)


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unique rows, index of each one's first row, inverse) of a (N, 3) float32,
    like np.unique(a, axis=0, return_index=True, return_inverse=True) (exact
    equality of the bits) but by a lexsort of two integer keys: np.unique with
    axis sorts rows as opaque records, which is slow."""
    b = np.ascontiguousarray(a, np.float32).view(np.uint32).astype(np.uint64)
    hi, lo = (b[:, 0] << np.uint64(32)) | b[:, 1], b[:, 2]
    order = np.lexsort((lo, hi))
    new = np.ones(len(a), bool)
    new[1:] = (hi[order][1:] != hi[order][:-1]) | (lo[order][1:] != lo[order][:-1])
    first = order[new]
    inverse = np.empty(len(a), np.int64)
    inverse[order] = np.cumsum(new) - 1
    return np.asarray(a)[first], first, inverse


def _allowance(weight: np.ndarray, mu: float) -> np.ndarray:
    """(N,) float32 mu / weight: the residual (lux) each point may leave out."""
    return np.minimum(mu / np.maximum(np.asarray(weight, np.float64), 1e-30), 3e38).astype(np.float32)


def plan_from_normals(vectors: np.ndarray, normals: np.ndarray, weight: np.ndarray, mu: float,
                      min_elements: int = defaults.LOD.min_elements) -> LodPlan:
    """plan_lod where E_i = max(0, n . v_i) (vectors (n, 3) float32 v_i) is not
    at hand: points of one facet share a row of E_i (one per distinct normal),
    so only those rows are formed; with more distinct normals than 1 in 8
    points, the whole (n, N) array is formed once for the plan."""
    from skypoint.light.ray_kernels import plan_columns

    nf = np.asarray(normals, np.float32)
    allowed = _allowance(weight, mu)
    if len(nf) == 0:
        return LodPlan(np.zeros(0, np.float32), np.zeros(0, np.int32))
    uniq, _, inverse = unique_rows(nf)
    if len(uniq) * 8 <= len(nf):
        return plan_shared(np.maximum(uniq @ vectors.T, 0.0), inverse.ravel(), allowed, min_elements)
    thr, used = plan_columns(np.maximum(vectors @ nf.T, 0.0), allowed, min_elements)
    return LodPlan(thr, used)


def plan_shared(e_groups: np.ndarray, group: np.ndarray, allowed: np.ndarray, min_elements: int) -> LodPlan:
    """plan_lod for points sharing a few E_i rows: e_groups (G, n), group (N,)
    the row of each point; one sort and running sum per row, a binary search per point."""
    n_el = e_groups.shape[1]
    es = np.sort(e_groups, axis=1)                     # ascending, zeros first
    run = np.cumsum(es, axis=1, dtype=np.float32)
    n_pos = (es > 0).sum(axis=1)
    thr = np.empty(len(group), np.float32)
    used = np.empty(len(group), np.int32)
    order = np.argsort(group, kind="stable")
    bounds = np.searchsorted(group[order], np.arange(len(es) + 1))
    for g in range(len(es)):
        idx = order[bounds[g]:bounds[g + 1]]
        if len(idx) == 0:
            continue
        m = int(n_pos[g])
        dropped = np.searchsorted(run[g], allowed[idx], side="left")   # running sums below the allowance
        j = np.minimum(np.maximum(n_el - dropped, min(min_elements, m)), m)
        t = np.maximum(es[g, np.clip(n_el - j, 0, n_el - 1)], np.float32(1e-30))
        k = n_el - np.searchsorted(es[g], t, side="left")            # ties at the threshold are kept
        thr[idx] = np.where(j == 0, np.inf, t)
        used[idx] = np.where(j == 0, 0, k)
    return LodPlan(thr, used)


def exposure_white(elements, sun) -> float:
    """The exposure white (lux): an unshadowed white horizontal surface's sky + sun
    illuminance, which tonemap maps to 0.8; mu defaults are fractions of it."""
    white = float(np.maximum(elements.directions[:, 2], 0.0) @ elements.energy)
    if sun is not None:
        white += max(0.0, sun.direct_normal_illuminance * float(sun.direction[2]))
    return white


def default_mu(elements, sun, residual: str = "scaled") -> float:
    """Default mu (lux x pixels): a fraction of exposure_white. The fraction depends
    on how the residual is estimated: defaults.LOD.mu_sampled_white_fraction when it is
    sampled ("sampled", unbiased), defaults.LOD.mu_pooled_white_fraction when it is
    pooled, defaults.LOD.mu_white_fraction for the others (plain, scaled)."""
    if residual == "pooled":
        frac = defaults.LOD.mu_pooled_white_fraction
    elif residual == "sampled":
        frac = defaults.LOD.mu_sampled_white_fraction
    else:
        frac = defaults.LOD.mu_white_fraction
    return frac * exposure_white(elements, sun)
