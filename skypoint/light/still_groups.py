"""The still's per-normal tables (skypoint/light/still_pooled.py): the pixels
of one plane orientation share their E_i, so a chunk's LOD plan, sorted
elements and running sums are formed once per group of pixels, not per pixel.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.jit import numba


def normal_groups(triangle: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(group (N,) int64, unique normals (G, 3) float32): pixels of one plane
    orientation share a group (first by triangle, then by its normal)."""
    tri_u, first, inv = np.unique(triangle, return_index=True, return_inverse=True)
    n_tri = np.asarray(normals, np.float32)[first]
    uniq, ginv = np.unique(n_tri, axis=0, return_inverse=True)
    return ginv.ravel()[inv.ravel()].astype(np.int64), uniq


@dataclass(frozen=True)
class GroupTables:
    """A chunk's tables for G groups of one normal, n elements, T plans.

    order: (G, n) int32 the elements by descending E_i; sorted_energy: (G, n)
    float32 their E_i (lux); rank: (G, n) int32 each element's place in order;
    plan_of: (M,) int64 each pixel's (group, kept count) plan; cumulative:
    (T, n + 1) float64 the plan's running sum of dropped E_i (0 < E_i, not
    among the kept) in element order, from 0; unshadowed_rgb: (G, 3) float64
    each group's unshadowed sky RGB (lux).
    """

    order: np.ndarray
    sorted_energy: np.ndarray
    rank: np.ndarray
    plan_of: np.ndarray
    cumulative: np.ndarray
    unshadowed_rgb: np.ndarray


def group_tables(energy: np.ndarray, group: np.ndarray, used: np.ndarray, colour: np.ndarray) -> GroupTables:
    """The GroupTables of per-group E_i energy (G, n) float32, each pixel's
    group (M,) and kept count used (M,); colour (n, 3) float64."""
    n_el = energy.shape[1]
    order = np.argsort(-energy, axis=1, kind="stable").astype(np.int32)
    sorted_energy = np.take_along_axis(energy, order, axis=1).astype(np.float32)
    keys, plan_of = np.unique(group * (n_el + 1) + used, return_inverse=True)
    plan_group, plan_kept = np.divmod(keys, n_el + 1)
    plan_threshold = np.where(plan_kept > 0, sorted_energy[plan_group, np.maximum(plan_kept - 1, 0)],
                              np.inf).astype(np.float32)
    plan_energy = energy[plan_group]
    cumulative = np.zeros((len(keys), n_el + 1))
    np.cumsum(np.where(plan_energy < plan_threshold[:, None], plan_energy, 0.0), axis=1, dtype=np.float64,
              out=cumulative[:, 1:])
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(n_el, dtype=order.dtype)[None, :], axis=1)
    return GroupTables(order, sorted_energy, rank, plan_of.ravel().astype(np.int64), cumulative,
                       energy.astype(np.float64) @ colour)


def plan_groups(energy: np.ndarray, group: np.ndarray, weight: np.ndarray | None, mu: float,
                min_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(threshold (M,), used (M,)) by the LOD rule (skypoint.light.lod.plan_lod)
    from per-group E_i energy (G, n) and each pixel's group."""
    from skypoint.light.lod import plan_shared
    from skypoint.light.ray_kernels import plan_columns

    n = len(group)
    if weight is None:
        return np.zeros(n, np.float32), (energy > 0).sum(axis=1).astype(np.int32)[group]
    allowed = np.minimum(mu / np.maximum(np.asarray(weight, np.float64), 1e-30), 3e38).astype(np.float32)
    if len(energy) * 8 <= n:
        plan = plan_shared(energy, group, allowed, min_elements)
        return plan.threshold, plan.used
    return plan_columns(np.ascontiguousarray(energy[group].T), allowed, min_elements)


@numba.njit(parallel=True, cache=True)
def _dropped(group, kept, sorted_energy, order, colour, unshadowed_rgb, out):
    for q in numba.prange(len(group)):
        g = group[q]
        k0, k1, k2 = 0.0, 0.0, 0.0
        for i in range(kept[q]):
            r, e = order[g, i], sorted_energy[g, i]
            k0 += e * colour[r, 0]
            k1 += e * colour[r, 1]
            k2 += e * colour[r, 2]
        out[q, 0] = max(unshadowed_rgb[g, 0] - k0, 0.0)
        out[q, 1] = max(unshadowed_rgb[g, 1] - k1, 0.0)
        out[q, 2] = max(unshadowed_rgb[g, 2] - k2, 0.0)


def dropped_rgb(tables: GroupTables, group: np.ndarray, kept: np.ndarray, colour: np.ndarray,
                out: np.ndarray) -> None:
    """out (M, 3) float64 = each pixel's unshadowed sky RGB less its kept
    (brightest kept (M,) int64) elements'; group (M,) int64."""
    _dropped(group, kept, tables.sorted_energy, tables.order, colour, tables.unshadowed_rgb, out)
