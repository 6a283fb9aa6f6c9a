"""The LOD residual estimators, one class each, chosen by name: what a point
gets for the sky elements LOD drops (paper §3.3; docs/lod.md#residual).

    "plain"    the residual unshadowed (the paper's)
    "scaled"   the residual times the kept elements' visible fraction
    "sampled"  each dropped element sampled with probability E_i / threshold (raycast; unbiased)
    "pooled"   sampled more sparsely, the visible fraction pooled over one plane's
               neighbours (raycast; skypoint/light/pooled.py)

"auto" is the backend's choice (its default_residual). Each estimator lights a
chunk of points through the raycast backend (chunk_light, a ChunkLight); plain
and scaled also combine the gpu backend's sums (combine).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.light.lod import LodPlan, plan_from_normals, plan_lod
from skypoint.light.ray_kernels import kept_and_sampled, thin_below, thin_pooled, weighted_sums

#: The estimators' names, "auto" first (the order the CLI and errors list them in).
RESIDUAL_NAMES = ("auto", "sampled", "pooled", "scaled", "plain")


@dataclass(frozen=True)
class ChunkLight:
    """The sky light at the M points of one chunk (raycast), in the chunk's order.

    sky_rgb: (M, 3) float64 sky RGB illuminance (lux): the kept elements shadowed plus the residual's estimate.
    sun_visibility: (M,) float32 in [0, 1].
    elements_used: (M,) int32 j_p, the elements LOD kept at each point.
    resample: (M,) bool, the points the pooled residual could not serve (to be lit
        again with the sampled one), or None where every point was served.
    """

    sky_rgb: np.ndarray
    sun_visibility: np.ndarray
    elements_used: np.ndarray
    resample: np.ndarray | None = None


def colour_sums(et: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """(N, 3) float64 sum over the elements of et (n, N) float32 times colour (n, 3) float32."""
    return (et.T @ colour).astype(np.float64)


def _unshadowed(backend, normals: np.ndarray, weight: np.ndarray | None, mu: float,
                min_elements: int) -> tuple[np.ndarray, LodPlan]:
    """(E_i (n, M) float32, the LOD plan) of a chunk's points."""
    et = backend.vectors @ normals.T                                   # (n_el, M) E_i
    np.maximum(et, 0.0, out=et)
    return et, plan_lod(et, normals, weight, mu, min_elements, columns=True)


def _cast_kept(backend, points: np.ndarray, normals: np.ndarray, et: np.ndarray,
               thr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kept elements (E_i >= thr, or all where thr is 0) cast: ((M, 3)
    their shadowed sum, (M, 3) their unshadowed sum, (M, 3) every element's
    unshadowed sum, (M, 3) float32 the ray origins); et is overwritten."""
    _, cls, origins = backend.ray_inputs(points, normals)
    lod = bool(np.any(thr > 0))
    unshadowed = colour_sums(et, backend.colour)
    if lod:
        et[et < thr[None, :]] = 0.0
    kept = colour_sums(et, backend.colour) if lod else unshadowed
    backend.rays.shade(et, backend.geometries(origins, normals, cls))
    return colour_sums(et, backend.colour), kept, unshadowed, origins


class Residual:
    """A LOD residual estimator (one of RESIDUALS).

    raycast_only: it needs the raycast backend (its rays sample the residual).
    min_elements: the fewest (brightest) elements LOD keeps at a point with it.
    """

    name = ""
    raycast_only = False
    min_elements = defaults.LOD.min_elements

    def chunk_light(self, backend, points: np.ndarray, normals: np.ndarray, weight: np.ndarray | None,
                    rank: np.ndarray | None, mu: float, min_elements: int) -> ChunkLight:
        """Plan, cast and estimate one chunk: points (M, 3) float64 and unit
        normals (M, 3) float32 in backend.order; weight (M,) screen_weight or
        None (no LOD); rank (M,) the points' Morton order; mu (lux x pixels).
        Here: the kept elements cast, the residual by combine."""
        et, plan = _unshadowed(backend, normals, weight, mu, min_elements)
        shadowed, kept, unshadowed, origins = _cast_kept(backend, points, normals, et, plan.threshold)
        sky = self.combine(shadowed, kept, unshadowed)
        return ChunkLight(sky, backend.sun_visibility(origins, normals), plan.used)

    def combine(self, shadowed: np.ndarray, kept: np.ndarray, unshadowed: np.ndarray) -> np.ndarray:
        """(N, 3) sky RGB lux from the kept elements' shadowed sum, their
        unshadowed sum and every element's unshadowed sum (each (N, 3) lux)."""
        raise NotImplementedError(f"the {self.name} residual is estimated by the rays, not combined")


class PlainResidual(Residual):
    """The residual unshadowed, as the paper adds it."""

    name = "plain"

    def combine(self, shadowed: np.ndarray, kept: np.ndarray, unshadowed: np.ndarray) -> np.ndarray:
        return shadowed + (unshadowed - kept)


class ScaledResidual(Residual):
    """The residual times the kept elements' visible fraction (luminance)."""

    name = "scaled"

    def combine(self, shadowed: np.ndarray, kept: np.ndarray, unshadowed: np.ndarray) -> np.ndarray:
        e, v = kept @ REC709_LUMA, shadowed @ REC709_LUMA
        return shadowed + (unshadowed - kept) * np.where(e > 0, v / np.where(e > 0, e, 1.0), 1.0)[:, None]


class SampledResidual(Residual):
    """Each dropped element sampled with probability E_i / threshold, a sampled
    ray counting the threshold (unbiased; ray_kernels.thin_below)."""

    name = "sampled"
    raycast_only = True

    def chunk_light(self, backend, points, normals, weight, rank, mu, min_elements) -> ChunkLight:
        et, plan = _unshadowed(backend, normals, weight, mu, min_elements)
        thr = plan.threshold
        if not np.any(thr > 0):                 # no LOD: every element cast
            sky, _, _, origins = _cast_kept(backend, points, normals, et, thr)
            return ChunkLight(sky, backend.sun_visibility(origins, normals), plan.used)
        h, cls, origins = backend.ray_inputs(points, normals)
        geometries = backend.geometries(origins, normals, cls)
        if backend.samples == 1:
            thin_below(et, thr, backend.sampling_start(h, cls))
            backend.rays.shade(et, geometries)
            sky = weighted_sums(et, thr, backend.colour)
        else:
            # several samples: a sampled pair counts thr times its visible fraction, not 0/1
            thin_below(et, thr, backend.sampling_start(h, cls))
            fraction = backend.rays.visible_fraction(et, geometries)
            np.maximum(et, thr[None, :], out=et, where=et != 0.0)
            et *= fraction
            sky = colour_sums(et, backend.colour)
        return ChunkLight(sky, backend.sun_visibility(origins, normals), plan.used)


class PooledResidual(Residual):
    """The dropped elements sampled `sparsity` times more sparsely than the
    sampled residual, their visible fraction pooled over each point's window
    of same-plane neighbours (skypoint/light/pooled.py); sparsity >= 1."""

    name = "pooled"
    raycast_only = True
    min_elements = defaults.LOD.pool_min_elements

    def __init__(self, sparsity: float = defaults.LOD.pool_sparsity):
        if not sparsity >= 1.0:
            raise ValueError(f"pool_sparsity must be >= 1, got {sparsity}")
        self.sparsity = float(sparsity)

    def chunk_light(self, backend, points, normals, weight, rank, mu, min_elements) -> ChunkLight:
        from skypoint.light.pooled import pooled_cast, window_starts

        if weight is not None and backend.fused:         # E_i formed inside one compiled packet loop
            plan = plan_from_normals(backend.vectors, normals, weight, mu, min_elements)
            _, cls, origins = backend.ray_inputs(points, normals)
            unshadowed, kept, kept_vis, dim_vis, dim_cast = pooled_cast(
                backend.rays.packets, backend.vectors, backend.colour, backend.luma,
                backend.geometries(origins, normals, cls)[0], plan.threshold, window_starts(normals, rank),
                self.sparsity)
        else:
            et, plan = _unshadowed(backend, normals, weight, mu, min_elements)
            if not np.any(plan.threshold > 0):      # no LOD: every element cast, nothing pooled
                sky, _, _, origins = _cast_kept(backend, points, normals, et, plan.threshold)
                return ChunkLight(sky, backend.sun_visibility(origins, normals), plan.used)
            _, cls, origins = backend.ray_inputs(points, normals)
            unshadowed, kept = thin_pooled(et, plan.threshold, window_starts(normals, rank), self.sparsity,
                                           backend.colour)
            fraction = backend.rays.visible_fraction(et, backend.geometries(origins, normals, cls))
            kept_vis, dim_vis, dim_cast = kept_and_sampled(et, fraction, plan.threshold, backend.colour,
                                                           backend.luma, self.sparsity)
        sky, resample = self.pool(points, normals, kept_vis, dim_vis, dim_cast, kept, unshadowed, rank)
        return ChunkLight(sky, backend.sun_visibility(origins, normals), plan.used, resample)

    @staticmethod
    def pool(points: np.ndarray, normals: np.ndarray, kept_vis: np.ndarray, dim_vis: np.ndarray,
             dim_cast: np.ndarray, kept: np.ndarray, unshadowed: np.ndarray,
             rank: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3) the kept elements' shadowed sum kept_vis plus the residual
        unshadowed - kept scaled by the pooled visible fraction of the sampled
        residual rays (luminance: dim_vis of the visible, dim_cast of all), or
        where the window cast none, by the kept elements' visible fraction;
        (N,) bool, the points to sample at the point instead (pooled.sample_at_point))."""
        from skypoint.light.pooled import pooled_fraction, sample_at_point

        residual = np.maximum(unshadowed - kept, 0.0)
        k_all, k_vis = kept @ REC709_LUMA, kept_vis @ REC709_LUMA
        kept_frac = np.where(k_all > 0, k_vis / np.where(k_all > 0, k_all, 1.0), 1.0)
        frac, weight = pooled_fraction(points, normals, dim_vis, dim_cast, defaults.LOD.pool_window,
                                       defaults.LOD.pool_reach_m, rank, kept_frac, defaults.LOD.pool_guide_tolerance,
                                       kernel=True)
        none = np.isnan(frac)
        frac[none] = kept_frac[none]
        return kept_vis + residual * frac[:, None], sample_at_point(weight, dim_vis, dim_cast)


#: The estimators by name ("auto" resolves to one of them per backend).
RESIDUALS: dict[str, type[Residual]] = {"plain": PlainResidual, "scaled": ScaledResidual,
                                        "sampled": SampledResidual, "pooled": PooledResidual}


def residual_estimator(name: str, pool_sparsity: float = defaults.LOD.pool_sparsity) -> Residual:
    """The estimator of a name ("auto" resolved already); pool_sparsity: the pooled one's."""
    if name not in RESIDUALS:
        raise ValueError(f"residual must be one of {', '.join(RESIDUAL_NAMES)}, got {name!r}")
    return PooledResidual(pool_sparsity) if name == "pooled" else RESIDUALS[name]()
