"""Exact visibility by ray casting (Embree): the reference backend, and the
one `auto` picks on a software GL renderer.

Rays are cast element-major (all points of a chunk towards one element, then
the next), the points of a chunk in Morton order and, within blocks of BLOCK
points, by stratum class, so runs of rays share a direction and start close
together: what Embree's packets want. With the "embree" engine
(skypoint/light/embree.py) the rays are built inside the packet loop and
their visibility multiplies the energies in place; with open3d's
RaycastingScene (the fallback) a ray buffer is written by compiled loops
(skypoint/light/ray_kernels.py) and cast in one call per chunk. Either way
the traversal dominates (docs/visibility.md#raycast).
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.light.ray_kernels import (count_pairs, element_rays, kept_and_sampled, scale_pairs, thin_below, thin_pooled,
                                        weighted_sums)
from skypoint.scene import Scene


#: Points per spatial block inside which rays are grouped by stratum class:
#: small enough that consecutive rays start close together (Embree's packets
#: stay coherent), large enough that each
#: (element, block, class) run holds ~16 rays of one direction.
BLOCK = 256


RAY_ENGINES = ("embree", "open3d")


def ray_engine() -> str:
    """"embree" (16-ray packets, skypoint/light/embree.py) where its library is
    installed, else "open3d"; SKYPOINT_RAY_ENGINE=open3d|embree forces one
    (anything else, or embree without its library, is an InputError)."""
    import os

    from skypoint.light.embree import find_library

    forced = os.environ.get("SKYPOINT_RAY_ENGINE", "").strip().lower()
    if forced and forced not in RAY_ENGINES:
        raise InputError(f"SKYPOINT_RAY_ENGINE={forced!r} is not a ray engine; valid: {', '.join(RAY_ENGINES)}")
    if forced == "embree" and find_library() is None:
        raise InputError("SKYPOINT_RAY_ENGINE=embree but Embree's library was not found (pip install embreex)")
    if forced:
        return forced
    return "embree" if find_library() else "open3d"


class RaycastVisibility:
    """Occlusion queries against one scene's triangles; engine "embree" or
    "open3d" (None: ray_engine()); both are Embree BVHs and give the same answers.
    quality: the embree engine's BVH build, "high" (many rays) or "medium"
    (a fast build for a few million rays; skypoint.light.embree)."""

    def __init__(self, scene: Scene, nthreads: int = 0, engine: str | None = None, quality: str = "high"):
        self.nthreads = nthreads
        self.engine = engine or ray_engine()
        if self.engine not in RAY_ENGINES:
            raise ValueError(f"engine must be one of {', '.join(RAY_ENGINES)}, got {self.engine!r}")
        vertices = np.ascontiguousarray(scene.vertices, np.float32)
        if self.engine == "embree":
            from skypoint.light.embree import EmbreeScene

            self.scene = EmbreeScene(vertices, scene.triangles, quality=quality)
        else:
            import open3d as o3d

            self._o3d = o3d
            self.scene = o3d.t.geometry.RaycastingScene()
            self.scene.add_triangles(o3d.core.Tensor(vertices),
                                     o3d.core.Tensor(np.ascontiguousarray(scene.triangles, np.uint32)))
        self._rays: np.ndarray | None = None

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        if len(rays) == 0:
            return np.zeros(0, bool)
        if self.engine == "embree":
            return self.scene.occluded(rays)
        t = self._o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays))
        hit = self.scene.test_occlusions(t, tnear=0.0, tfar=np.inf, nthreads=self.nthreads).numpy()
        return hit.view(bool) if hit.dtype.itemsize == 1 else hit.astype(bool)

    def buffer(self, m: int) -> np.ndarray:
        """A reused (m, 6) float32 ray buffer (fresh pages cost as much as the rays)."""
        if self._rays is None or len(self._rays) < m:
            self._rays = np.empty((int(m * 1.25) + 1024, 6), np.float32)
        return self._rays[:m]

    def sun(self, origins: np.ndarray, direction: np.ndarray, lit_side: np.ndarray) -> np.ndarray:
        """(N,) float32 1 where the sun (unit direction (3,)) is visible, else 0."""
        h = np.zeros(len(origins), np.float32)
        idx = np.flatnonzero(lit_side)
        if len(idx):
            rays = np.empty((len(idx), 6), np.float32)
            rays[:, :3] = origins[idx]
            rays[:, 3:] = np.asarray(direction, np.float32)
            h[idx] = ~self.occluded(rays)
        return h


def offset_origins(points: np.ndarray, normals: np.ndarray,
                   offset: float = defaults.RAYCAST.ray_origin_offset_m) -> np.ndarray:
    """(N, 3) float32 ray origins moved `offset` m along the normals."""
    return (np.asarray(points, np.float64) + offset * np.asarray(normals, np.float64)).astype(np.float32)


class RaycastBackend:
    """The engine's raycast backend: sky visibility sums and sun visibility."""

    #: The backend's name (skypoint.backends.VISIBILITY).
    name = "raycast"

    @staticmethod
    def default_ambient(samples: int = 1) -> str:
        """The residual estimator "auto" means here (rays are what LOD saves):
        "pooled" with one sample per element (fewer rays than the sampled
        residual for a database's colouring: docs/lod.md#pooled), "sampled" with
        several (it converges without bias as samples grow, the pooled one to
        within its window's averaging)."""
        return "pooled" if int(samples) == 1 else "sampled"

    def __init__(self, scene: Scene, elements, sun, chunk: int = defaults.RAYCAST.engine_chunk_points,
                 strata: int = defaults.RAYCAST.element_strata, samples: int = 1, sampled: bool = False,
                 quality: str = "high", pooled: bool = False,
                 pool_sparsity: float = defaults.LOD.pool_sparsity):
        from skypoint.light.sampling import class_directions, element_offsets, strata_directions

        self.rays = RaycastVisibility(scene, quality=quality)
        self.sun = sun
        self.chunk, self.samples = chunk, int(samples)
        self.strata = strata
        if not 1 <= self.samples <= strata:
            raise ValueError(f"samples per element must be 1..{strata}, got {samples}")
        self.vectors = (elements.directions * elements.energy[:, None]).astype(np.float32)
        self.colour = np.asarray(elements.colour, np.float32)
        self.luma = self.colour @ REC709_LUMA.astype(np.float32)      # (n,) the colours' luminance (~1)
        self.table = strata_directions(elements, strata)
        self.representative = np.asarray(elements.directions, np.float32)
        # (samples, n, S, 3) -> per sample (n, S, 3): direction of element i for class c
        self.strata_dirs = np.ascontiguousarray(
            class_directions(self.table, element_offsets(len(elements), strata), self.samples))
        cos_r = np.einsum("nsk,nk->ns", self.table, self.representative).min(axis=1)
        spread = np.sqrt(np.clip(1.0 - cos_r.astype(np.float64) ** 2, 0.0, 1.0)) + 1e-6
        # E_i below this may come from an element straddling the point's plane
        self.straddle = (np.linalg.norm(self.vectors, axis=1) * spread).astype(np.float32)
        self.sampled = bool(sampled)
        self.pooled = bool(pooled)      # skypoint/light/pooled.py
        if not pool_sparsity >= 1.0:
            raise ValueError(f"pool_sparsity must be >= 1, got {pool_sparsity}")
        self.pool_sparsity = float(pool_sparsity)
        # a fixed scramble of the stratum classes (see _sampling_start)
        self.class_order = np.random.default_rng(3).permutation(strata).astype(np.float32)

    def order(self, points: np.ndarray) -> np.ndarray:
        """Permutation of a chunk's points (in Morton order) into blocks of BLOCK
        points, by stratum class inside a block, so a run of rays shares a direction."""
        from skypoint.light.sampling import point_hash

        cls = (point_hash(points) % np.uint32(self.strata)).astype(np.int64)
        groups = (np.arange(len(points)) // BLOCK) * self.strata + cls
        return np.argsort(groups, kind="stable")

    def chunk_visibility(self, points: np.ndarray, normals: np.ndarray, et: np.ndarray,
                         thr: np.ndarray, rank: np.ndarray | None = None, residual: str | None = None) -> dict:
        """Shadowed sums for one chunk of N points (ordered by self.order).

        points (N, 3) float64, normals (N, 3) float32 unit; et (n, N) float32 the
        unshadowed E_i (lux), overwritten; thr (N,) float32: an element is
        evaluated iff E_i >= thr (0: all). The others: with `sampled`, sampled
        with probability E_i / thr, each counting thr (unbiased); with
        `pooled`, sampled pool_sparsity times more sparsely, the window's
        pooled visible fraction applied (skypoint/light/pooled.py). rank: the
        points' Morton order for the windows (computed when None). residual
        "sampled" or "pooled" overrides the backend's own for this chunk.
        Returns float64 arrays: "vis" (N, 3) sum_i H_i E_i colour_i, "eval"
        (N, 3) the same unshadowed (None when sampled), "all" (N, 3) the sum
        over every element, "sun" (N,) sun visibility in [0, 1].
        """
        from skypoint.light.pooled import window_starts

        h, cls, origins = self._ray_inputs(points, normals)
        lod = bool(np.any(thr > 0))
        pooled = lod and (residual == "pooled" if residual else self.pooled)
        weighted = lod and not pooled and (residual == "sampled" if residual else self.sampled)
        if pooled:      # one pass: the sums over all and the kept elements, and the thinning
            out = dict(zip(("all", "kept"), thin_pooled(et, thr, window_starts(normals, rank),
                                                        self.pool_sparsity, self.colour)))
        else:
            out = {"all": (et.T @ self.colour).astype(np.float64)}
        if weighted:
            thin_below(et, thr, self._sampling_start(h, cls))
        elif lod and not pooled:
            et[et < thr[None, :]] = 0.0
        # several samples with the sampled residual: its weights (E_i kept, thr
        # sampled) are applied before the visible fraction, which is not 0/1
        fractional = weighted and self.samples > 1
        # eval: the kept elements unshadowed, for the ambient residuals (sampled needs none)
        out["eval"] = None if weighted or pooled else (self._sums(et, thr, False) if lod else out["all"])
        if self.rays.engine == "embree":       # rays straight into packets, no ray buffer
            count = np.zeros(et.shape, np.uint8)
            for k in range(self.samples):
                self.rays.scene.element_visibility(et, origins, normals, self.strata_dirs[k], cls, self.straddle,
                                                   self.representative, count)
            if pooled:                          # the pooled sums read the hits
                vis, relative = count, False
            else:
                if fractional:                  # a sampled pair counts thr times its visible fraction
                    np.maximum(et, thr[None, :], out=et, where=et != 0.0)
                et *= count if self.samples == 1 else count * np.float32(1.0 / self.samples)
        else:
            planned = et.copy() if pooled or fractional else None
            self._buffered_visibility(et, origins, normals, cls)
            if pooled:
                et, vis, relative = planned, et, True
            elif fractional:
                frac = np.divide(et, planned, out=np.zeros_like(et), where=planned != 0.0)
                np.maximum(planned, thr[None, :], out=planned, where=planned != 0.0)
                et = planned * frac
        if pooled:
            kept_vis, dim_vis, dim_cast = kept_and_sampled(et, vis, thr, self.colour, self.luma, self.pool_sparsity,
                                                           self.samples, relative)
            out["vis"], out["sparse"] = self._pool(points, normals, kept_vis, dim_vis, dim_cast, out["kept"],
                                                   out["all"], rank)
        else:
            out["vis"] = self._sums(et, thr, weighted and not fractional)
        out["sun"] = self._sun(origins, normals)
        return out

    @property
    def fused(self) -> bool:
        """Whether LOD chunks go through pooled_chunk (the pooled residual on Embree, one sample)."""
        return self.pooled and self.rays.engine == "embree" and self.samples == 1

    def pooled_chunk(self, points: np.ndarray, normals: np.ndarray, thr: np.ndarray,
                     rank: np.ndarray | None = None) -> dict:
        """chunk_visibility with the pooled residual, in one compiled loop
        (skypoint/light/pooled.py pooled_cast): no (elements x points) array."""
        from skypoint.light.pooled import pooled_cast, window_starts

        h, cls, origins = self._ray_inputs(points, normals)
        all_, kept_all, kept_vis, dim_vis, dim_cast = pooled_cast(
            self.rays.scene, self.vectors, self.colour, self.luma, origins, normals,
            self.strata_dirs[0], cls, self.straddle, self.representative, thr, window_starts(normals, rank),
            self.pool_sparsity)
        vis, sparse = self._pool(points, normals, kept_vis, dim_vis, dim_cast, kept_all, all_, rank)
        return {"all": all_, "eval": None, "sun": self._sun(origins, normals), "vis": vis, "sparse": sparse}

    def _ray_inputs(self, points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(point hash (N,) uint32, stratum class (N,) int64, ray origins (N, 3) float32) of a chunk."""
        from skypoint.light.sampling import point_hash

        h = point_hash(points)
        return h, (h % np.uint32(self.strata)).astype(np.int64), offset_origins(points, normals)

    def _sun(self, origins: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(N,) float32 sun visibility in [0, 1] (0 facing away, or without a sun)."""
        if self.sun is None:
            return np.zeros(len(origins), np.float32)
        lit = normals @ self.sun.direction.astype(np.float32) > 0
        return self.rays.sun(origins, self.sun.direction, lit)

    def _pool(self, points: np.ndarray, normals: np.ndarray, kept_vis: np.ndarray, dim_vis: np.ndarray,
              dim_cast: np.ndarray, kept_all: np.ndarray, all_: np.ndarray,
              rank: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3) the kept elements' shadowed sum kept_vis plus the residual
        all_ - kept_all scaled by the pooled visible fraction of the sampled
        residual rays (luminance: dim_vis of the visible, dim_cast of all), or
        where the window cast none, by the kept elements' visible fraction;
        (N,) bool, the points to sample at the point instead: the window's
        weight, in points near it, is under defaults.LOD.pool_min_neighbours, or none
        of the point's own residual rays was visible)."""
        from skypoint.light.pooled import pooled_fraction, sample_at_point

        residual = np.maximum(all_ - kept_all, 0.0)
        k_all, k_vis = kept_all @ REC709_LUMA, kept_vis @ REC709_LUMA
        kept_frac = np.where(k_all > 0, k_vis / np.where(k_all > 0, k_all, 1.0), 1.0)
        frac, weight = pooled_fraction(points, normals, dim_vis, dim_cast, defaults.LOD.pool_window,
                                       defaults.LOD.pool_reach_m, rank, kept_frac, defaults.LOD.pool_guide_tolerance,
                                       kernel=True)
        none = np.isnan(frac)
        frac[none] = kept_frac[none]
        return kept_vis + residual * frac[:, None], sample_at_point(weight, dim_vis, dim_cast)

    @staticmethod
    def _hash_start(h: np.ndarray) -> np.ndarray:
        """(N,) float32 in [0, 1) from hash bits independent of the stratum class."""
        return ((h >> np.uint32(8)).astype(np.float32) / np.float32(2**24)).astype(np.float32)

    def _sampling_start(self, h: np.ndarray, cls: np.ndarray) -> np.ndarray:
        """(N,) float32 in [0, 1): where each point's systematic sampling of its
        dropped elements starts. Points of one stratum class (runs in self.order)
        start within 1/S of each other, so they sample mostly the same elements
        and a packet keeps one direction; the classes' starts are scrambled
        (a fixed permutation) so an element is not sampled by a run of
        neighbouring strata only."""
        return ((self.class_order[cls] + self._hash_start(h)) / np.float32(self.strata)).astype(np.float32)

    def _buffered_visibility(self, et: np.ndarray, origins: np.ndarray, normals: np.ndarray,
                             cls: np.ndarray) -> None:
        """et *= visibility, through a ray buffer (engines without packets)."""
        offsets = count_pairs(et)
        m_el = int(offsets[-1])
        rays = self.rays.buffer(m_el)
        element_rays(et, offsets, origins, normals, self.strata_dirs[0], cls, self.straddle,
                     self.representative, rays)
        if self.samples == 1:
            scale_pairs(et, offsets, ~self.rays.occluded(rays))
        else:
            vis = (~self.rays.occluded(rays)).astype(np.float32)
            for k in range(1, self.samples):
                element_rays(et, offsets, origins, normals, self.strata_dirs[k], cls, self.straddle,
                             self.representative, rays)
                vis += ~self.rays.occluded(rays)
            vis /= self.samples
            scale_pairs(et, offsets, vis)

    def _sums(self, et: np.ndarray, thr: np.ndarray, weighted: bool) -> np.ndarray:
        """(N, 3) float64 sum of et's E_i times colour; weighted: sampled E_i count thr."""
        if weighted:
            return weighted_sums(et, thr, self.colour)
        return (et.T @ self.colour).astype(np.float64)

    def evaluate(self, points: np.ndarray, normals: np.ndarray, threshold: np.ndarray,
                 progress=None) -> tuple[np.ndarray, np.ndarray]:
        """vis_rgb (N, 3) float64 = sum_i H_i E_i colour_i over E_i >= threshold, and
        sun visibility (N,) float32 in [0, 1] (the interface the gpu backend shares)."""
        n = len(points)
        vis = np.zeros((n, 3))
        sun = np.zeros(n, np.float32)
        for s in range(0, n, self.chunk):
            idx = s + self.order(points[s:s + self.chunk])
            nf = normals[idx].astype(np.float32)
            et = np.maximum(self.vectors @ nf.T, 0.0)
            r = self.chunk_visibility(points[idx], nf, et, threshold[idx].astype(np.float32))
            vis[idx], sun[idx] = r["vis"], r["sun"]
            if progress is not None:
                progress(min(s + self.chunk, n))
        return vis, sun
