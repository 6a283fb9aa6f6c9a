"""Sky and sun illuminance at surface points with shadows (paper §3.1-3.3).

    engine = IlluminanceEngine(scene, elements, sun)   # skypoint.backends': backend="auto"
    result = engine.evaluate(points, normals, lod)     # Illuminance, lux

E_sky(p) = sum_i H_i(p) E_i(p) over the elements LOD keeps, plus a residual
estimate for the rest (the `ambient` estimators); E_i = max(0, n . v_i), v_i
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
from skypoint.light.lod import default_mu, plan_from_normals, plan_lod, screen_weight
from skypoint.light.result import Illuminance, LodInputs
from skypoint.scene import Scene
from skypoint.sky.types import SkyElements, Sun

AMBIENTS = ("auto", "sampled", "pooled", "scaled", "plain")


class IlluminanceEngine:
    """Keeps the scene's BVH or shadow-map resources alive across evaluate() calls.

    scene, elements, sun: what to light with (sun None or DNI 0: no sun).
    backend: the visibility backend's class (RaycastBackend when None; by
        name, "auto" | "gpu" | "raycast": skypoint.backends.IlluminanceEngine).
    mu: LOD error bound in lux x pixels (default: lod.default_mu, a fraction of
        the exposure white that depends on the residual estimator); pixel_solid_angle: Omega_pixel (sr), alpha = 1/Omega.
    samples: visibility samples per (point, element) pair, 1..defaults.RAYCAST.element_strata
        (raycast: jittered rays; gpu: shadow maps per element at jittered directions).
    ambient: the residual estimator. "auto" (default_ambient); "sampled"
        (raycast: each dropped element sampled with probability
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
                 ambient: str = "auto", chunk: int = defaults.RAYCAST.engine_chunk_points,
                 samples: int = 1, bvh_quality: str = "high",
                 pool_sparsity: float = defaults.LOD.pool_sparsity, **gpu_options):
        if scene.n_triangles == 0:
            raise InputError("the scene has no triangles", scene.sources[0] if scene.sources else None)
        if ambient not in AMBIENTS:
            raise ValueError(f"ambient must be one of {', '.join(AMBIENTS)}, got {ambient!r}")
        self.scene, self.elements = scene, elements
        self.sun = sun if sun is not None and sun.direct_normal_illuminance > 0 else None
        if backend is None:
            from skypoint.light.raycast import RaycastBackend as backend
        self.backend = backend.name
        if ambient == "auto":
            ambient = backend.default_ambient(samples)
        if ambient in ("sampled", "pooled") and self.backend != "raycast":
            raise InputError(f"the {ambient} LOD residual needs the raycast backend, not {self.backend}")
        self.ambient, self.chunk = ambient, int(chunk)
        # the brightest elements every point keeps: fewer when the residual is
        # pooled, which is less noisy than their own one ray each
        self.min_elements = defaults.LOD.pool_min_elements if ambient == "pooled" else defaults.LOD.min_elements
        self.mu = default_mu(elements, self.sun, ambient) if mu is None else float(mu)
        # the pooled residual's sparse points take the sampled one, at its default mu
        self.mu_sampled = default_mu(elements, self.sun, "sampled")
        self.alpha = 1.0 / float(pixel_solid_angle)
        self.vectors = (elements.directions * elements.energy[:, None]).astype(np.float32)  # (n, 3) v_i
        self.colour = np.asarray(elements.colour, np.float64)
        if self.backend == "raycast":
            self.visibility = backend(scene, elements, self.sun, chunk=self.chunk, samples=samples,
                                      sampled=ambient == "sampled", pooled=ambient == "pooled",
                                      quality=bvh_quality, pool_sparsity=pool_sparsity)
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

    def _residual(self, vis: np.ndarray, ev: np.ndarray, all_: np.ndarray) -> np.ndarray:
        """(N, 3) sky RGB lux: evaluated sum vis plus the residual all_ - ev by self.ambient."""
        if self.ambient in ("sampled", "pooled"):   # the backend estimated the residual in vis
            return vis
        residual = all_ - ev
        if self.ambient == "scaled":
            e, v = ev @ REC709_LUMA, vis @ REC709_LUMA
            residual = residual * np.where(e > 0, v / np.where(e > 0, e, 1.0), 1.0)[:, None]
        return vis + residual

    def _raycast(self, p, nn, weight, progress):
        """Chunk by chunk: plan, cast, combine (points p (N, 3) in Morton order)."""
        n = len(p)
        rgb = np.zeros((n, 3))
        sun = np.zeros(n, np.float32)
        used = np.zeros(n, np.int32)
        vb = self.visibility
        for s in range(0, n, self.chunk):
            idx = s + vb.order(p[s:s + self.chunk])
            rgb[idx], sun[idx], used[idx], sparse = self._raycast_part(p, nn, weight, idx)
            if sparse is not None and np.any(sparse):
                # points whose window pooled too few points (a sparse database,
                # a lone sensor, a point in a shade its neighbours are not in)
                # again with the sampled residual, which needs no neighbours
                sub = idx[sparse]
                rgb[sub], sun[sub], used[sub], _ = self._raycast_part(p, nn, weight, sub, fallback=True)
            if progress is not None:
                progress(min(s + self.chunk, n))
        return rgb, sun, used

    def _raycast_part(self, p, nn, weight, sub, fallback: bool = False):
        """(sky RGB (M, 3), sun visibility (M,), j_p (M,), the points the
        pooled residual had too few neighbours for (M,) bool or None) of the
        points sub of a chunk: plan, cast, combine, with the engine's residual
        estimator and mu, or with fallback, the sampled one at its default mu."""
        vb = self.visibility
        nf = nn[sub].astype(np.float32)
        w = None if weight is None else weight[sub]
        pooled = w is not None and self.ambient == "pooled" and not fallback
        if pooled and vb.fused:                                    # E_i formed inside the cast
            plan = plan_from_normals(self.vectors, nf, w, self.mu, self.min_elements)
            r = vb.pooled_chunk(p[sub], nf, plan.threshold, rank=sub)
        else:
            mu, keep = (self.mu_sampled, defaults.LOD.min_elements) if fallback else (self.mu, self.min_elements)
            et = self.vectors @ nf.T                                   # (n_el, M) E_i
            np.maximum(et, 0.0, out=et)
            plan = plan_lod(et, nf, w, mu, keep, columns=True)
            r = vb.chunk_visibility(p[sub], nf, et, plan.threshold, rank=sub, residual="sampled" if fallback else None)
        return (self._residual(r["vis"], r["eval"], r["all"]), r["sun"], plan.used,
                r.get("sparse") if pooled else None)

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
        return self._residual(vis_rgb, eval_rgb, all_rgb), sun_vis, used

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
