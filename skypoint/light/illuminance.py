"""Sky and sun illuminance at surface points with shadows (paper §3.1-3.3).

    engine = IlluminanceEngine(scene, elements, sun)   # skypoint.backends': backend="auto"
    result = engine.evaluate(points, normals, lod)     # Illuminance, lux

E_sky(p) = sum_i H_i(p) E_i(p) over the elements LOD keeps, plus a residual
estimate for the rest (the `residual` estimators, skypoint/light/residual.py); E_i = max(0, n . v_i), v_i
the element's illuminance vector, H_i its visibility sampled inside the
element (skypoint/light/sampling.py). E_sun(p) = DNI * max(0, n . s) * H_sun(p).
Backends (a class handed in; by name through skypoint.backends, so this
tier imports no GL): "raycast" (open3d/Embree, exact, the reference) and "gpu" (shadow
maps, moderngl); "auto" takes gpu on hardware GL, raycast on software GL.
See docs/visibility.md and docs/lod.md#residual.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.geometry.morton import morton_order
from skypoint.light.inputs import check_lod, check_points
from skypoint.light.lod import default_mu, plan_lod, screen_weight
from skypoint.light.residual import RESIDUAL_NAMES, RESIDUALS, ChunkLight, SampledResidual, residual_estimator
from skypoint.light.result import Illuminance, LodInputs
from skypoint.scene import Scene
from skypoint.sky.types import SkyElements, Sun


class IlluminanceEngine:
    """Keeps the scene's BVH or shadow-map resources alive across evaluate() calls.

    scene, elements, sun: what to light with (sun None or DNI 0: no sun).
    backend: the visibility backend's class (RaycastBackend when None; by
        name, "auto" | "gpu" | "raycast": skypoint.backends.IlluminanceEngine).
    mu: LOD error bound in lux x pixels (default: lod.default_mu, a fraction of
        the exposure white that depends on the residual estimator); pixel_solid_angle: Omega_pixel (sr), alpha = 1/Omega.
    samples: visibility samples per (point, element) pair, 1..defaults.RAYCAST.element_strata
        (raycast: jittered rays; gpu: shadow maps per element at jittered directions).
    residual: the residual estimator by name (skypoint.light.residual):
        "auto" (the backend's default_residual); "sampled" (raycast: each dropped element sampled with probability
        E_i / threshold, unbiased); "pooled" (raycast: sampled more sparsely,
        the visible fraction pooled over one plane's neighbours,
        skypoint/light/pooled.py); "scaled" (the residual times the kept
        elements' visible fraction); "plain" (unshadowed, the paper's).
    pool_sparsity: how many times more sparsely than "sampled" the pooled
        residual samples the dropped elements (>= 1; defaults.LOD.pool_sparsity).
    bvh_quality: raycast's BVH build, "high" (default: many rays, a colouring)
        or "medium" (a quicker build, slower rays: a still image).
    gpu_options: keyword arguments of GpuVisibility (regions="grid"|"view",
        viewer=eye, n_regions=2, tile=..., sun_tile=...).
    """

    def __init__(self, scene: Scene, elements: SkyElements, sun: Sun | None, backend: type | None = None, *,
                 mu: float | None = None, pixel_solid_angle: float = defaults.LOD.pixel_solid_angle_sr,
                 residual: str = "auto", chunk: int = defaults.RAYCAST.engine_chunk_points,
                 samples: int = 1, bvh_quality: str = "high",
                 pool_sparsity: float = defaults.LOD.pool_sparsity, **gpu_options):
        if scene.n_triangles == 0:
            raise InputError("the scene has no triangles", scene.sources[0] if scene.sources else None)
        if residual not in RESIDUAL_NAMES:
            raise ValueError(f"residual must be one of {', '.join(RESIDUAL_NAMES)}, got {residual!r}")
        self.scene, self.elements = scene, elements
        self.sun = sun if sun is not None and sun.direct_normal_illuminance > 0 else None
        if backend is None:
            from skypoint.light.raycast import RaycastBackend as backend
        self.backend = backend.name
        if residual == "auto":
            residual = backend.default_residual(samples)
        if RESIDUALS[residual].raycast_only and self.backend != "raycast":
            raise InputError(f"the {residual} LOD residual needs the raycast backend, not {self.backend}")
        if self.backend == "raycast" and not pool_sparsity >= 1.0:
            raise ValueError(f"pool_sparsity must be >= 1, got {pool_sparsity}")
        self.residual, self.chunk = residual, int(chunk)
        #: the estimator of that name (skypoint.light.residual.RESIDUALS)
        self.estimator = residual_estimator(residual, pool_sparsity)
        # the brightest elements every point keeps: fewer when the residual is
        # pooled, which is less noisy than their own one ray each
        self.min_elements = self.estimator.min_elements
        self.mu = default_mu(elements, self.sun, residual) if mu is None else float(mu)
        # the pooled residual's sparse points take the sampled one, at its default mu
        self.mu_sampled = default_mu(elements, self.sun, "sampled")
        self.alpha = 1.0 / float(pixel_solid_angle)
        self.vectors = (elements.directions * elements.energy[:, None]).astype(np.float32)  # (n, 3) v_i
        self.colour = np.asarray(elements.colour, np.float64)
        if self.backend == "raycast":
            self.visibility = backend(scene, elements, self.sun, chunk=self.chunk, samples=samples,
                                      quality=bvh_quality)
        else:
            self.visibility = backend(scene, elements, self.sun, samples=samples, **gpu_options)

    def unshadowed(self, normals: np.ndarray) -> np.ndarray:
        """(N, n) float32 E_i = max(0, n . v_i) in lux."""
        return np.maximum(normals.astype(np.float32) @ self.vectors.T, 0.0)

    def evaluate(self, points, normals, lod: LodInputs | None = None, *, source: str | None = None,
                 progress: Callable[[int], None] | None = None) -> Illuminance:
        """Illuminance at points (N, 3) m with unit normals (N, 3); lod None = every element."""
        points, normals = check_points(points, normals, source)
        lod = check_lod(lod, len(points), source)
        n = len(points)
        if n == 0:
            return Illuminance(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int32))
        order = morton_order(points)
        weight = None if lod is None else screen_weight(lod, self.alpha)[order]
        if self.backend == "raycast":
            rgb, sun_vis, used = self._raycast(points[order], normals[order], weight, progress)
        else:
            rgb, sun_vis, used = self._gpu(points[order], normals[order], weight, progress)
        nn = normals[order]
        sky_rgb = np.empty((n, 3))
        sun_lux = np.zeros(n)
        used_out = np.empty_like(used)
        sky_rgb[order], used_out[order] = rgb, used
        if self.sun is not None:
            cos = np.maximum(nn @ self.sun.direction, 0.0)
            sun_lux[order] = self.sun.direct_normal_illuminance * cos * sun_vis
        return Illuminance(sky_rgb @ REC709_LUMA, sun_lux, sky_rgb, used_out)

    def _raycast(self, p, nn, weight, progress):
        """Chunk by chunk: plan, cast, combine (points p (N, 3) in Morton order)."""
        n = len(p)
        rgb = np.zeros((n, 3))
        sun = np.zeros(n, np.float32)
        used = np.zeros(n, np.int32)
        vb = self.visibility
        for s in range(0, n, self.chunk):
            idx = s + vb.order(p[s:s + self.chunk])
            light = self._chunk_light(p, nn, weight, idx)
            rgb[idx], sun[idx], used[idx] = light.sky_rgb, light.sun_visibility, light.elements_used
            if light.resample is not None and np.any(light.resample):
                # points whose window pooled too few points (a sparse database,
                # a lone sensor, a point in a shade its neighbours are not in)
                # again with the sampled residual, which needs no neighbours
                sub = idx[light.resample]
                again = self._chunk_light(p, nn, weight, sub, fallback=True)
                rgb[sub], sun[sub], used[sub] = again.sky_rgb, again.sun_visibility, again.elements_used
            if progress is not None:
                progress(min(s + self.chunk, n))
        return rgb, sun, used

    def _chunk_light(self, p, nn, weight, sub, fallback: bool = False) -> ChunkLight:
        """The light of the points sub of a chunk with the engine's residual
        estimator and mu, or with fallback, the sampled one at its default mu."""
        nf = nn[sub].astype(np.float32)
        w = None if weight is None else weight[sub]
        if fallback:
            return SampledResidual().chunk_light(self.visibility, p[sub], nf, w, sub, self.mu_sampled,
                                                 defaults.LOD.min_elements)
        return self.estimator.chunk_light(self.visibility, p[sub], nf, w, sub, self.mu, self.min_elements)

    def _gpu(self, p, nn, weight, progress):
        """Plan every point, then one shadow-map pass set over all of them."""
        n = len(p)
        threshold = np.zeros(n, np.float32)
        used = np.zeros(n, np.int32)
        all_rgb = np.zeros((n, 3))
        eval_rgb = np.zeros((n, 3))
        for s in range(0, n, self.chunk):
            sl = slice(s, s + self.chunk)
            e = self.unshadowed(nn[sl])
            plan = plan_lod(e, nn[sl], None if weight is None else weight[sl], self.mu)
            threshold[sl], used[sl] = plan.threshold, plan.used
            mask = (e >= plan.threshold[:, None]) & (e > 0)
            all_rgb[sl] = e @ self.colour
            eval_rgb[sl] = np.where(mask, e, 0.0) @ self.colour
        vis_rgb, sun_vis = self.visibility.evaluate(p, nn, threshold, progress=progress)
        return self.estimator.combine(vis_rgb, eval_rgb, all_rgb), sun_vis, used

    def close(self) -> None:
        """Release GL resources (raycast: nothing)."""
        close = getattr(self.visibility, "close", None)
        if close is not None:
            close()


def compute_illuminance(scene: Scene, elements: SkyElements, sun: Sun | None, points: np.ndarray,
                        normals: np.ndarray, lod: LodInputs | None = None, *, backend: type | None = None,
                        mu: float | None = None, progress: Callable[[int], None] | None = None,
                        batch: int = defaults.PREPROCESS.colour_batch_points, source: str | None = None,
                        **options) -> Illuminance:
    """Illuminance (lux) at N points, in batches of `batch` so memory stays bounded for any N.

    points (N, 3) m, normals (N, 3) unit; lod None evaluates every element;
    progress(k) is called with the number of points finished so far;
    backend: IlluminanceEngine's (by name: skypoint.backends.compute_illuminance).
    """
    points, normals = check_points(points, normals, source)
    lod = check_lod(lod, len(points), source)
    engine = IlluminanceEngine(scene, elements, sun, backend, mu=mu, **options)
    n = len(points)
    # the outputs are allocated once and filled batch by batch (concatenating
    # the batches' results would hold them twice)
    out = Illuminance(np.zeros(n), np.zeros(n), np.zeros((n, 3)), np.zeros(n, np.int32))
    try:
        for s in range(0, n, batch):
            sl = slice(s, s + batch)
            sub = None if lod is None else LodInputs(lod.distance[sl], lod.footprint[sl], lod.cos_view[sl])
            r = engine.evaluate(points[sl], normals[sl], sub)
            for f in ("sky_lux", "sun_lux", "sky_rgb", "elements_used"):
                getattr(out, f)[sl] = getattr(r, f)
            if progress is not None:
                progress(min(s + batch, n))
    finally:
        engine.close()
    return out
