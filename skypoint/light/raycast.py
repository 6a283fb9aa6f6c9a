"""Exact visibility by ray casting (Embree): the reference backend, and the
one `auto` picks on a software GL renderer.

Rays are cast element-major (all points of a chunk towards one element, then
the next), the points of a chunk in Morton order and, within blocks of BLOCK
points, by stratum class, so runs of rays share a direction and start close
together: what Embree's packets want. The ray engine (skypoint/light/rays.py)
is "embree" (the rays built inside the packet loop) or "open3d" (a ray buffer
written by compiled loops, cast in one call per chunk); the LOD residual
estimators (skypoint/light/residual.py) drive a chunk's cast through this
backend. Either way the traversal dominates (docs/visibility.md#raycast).
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.light.ray_kernels import RayGeometry, ray_geometry
from skypoint.light.rays import ray_caster
from skypoint.scene import Scene


#: Points per spatial block inside which rays are grouped by stratum class:
#: small enough that consecutive rays start close together (Embree's packets
#: stay coherent), large enough that each
#: (element, block, class) run holds ~16 rays of one direction.
BLOCK = 256


def offset_origins(points: np.ndarray, normals: np.ndarray,
                   offset: float = defaults.RAYCAST.ray_origin_offset_m) -> np.ndarray:
    """(N, 3) float32 ray origins moved `offset` m along the normals."""
    return (np.asarray(points, np.float64) + offset * np.asarray(normals, np.float64)).astype(np.float32)


class RaycastBackend:
    """The engine's raycast backend: a chunk's rays, sky visibility and sun visibility."""

    #: The backend's name (skypoint.backends.VISIBILITY).
    name = "raycast"

    @staticmethod
    def default_residual(samples: int = 1) -> str:
        """The residual estimator "auto" means here (rays are what LOD saves):
        "pooled" with one sample per element (fewer rays than the sampled
        residual for a database's colouring: docs/lod.md#pooled), "sampled" with
        several (it converges without bias as samples grow, the pooled one to
        within its window's averaging)."""
        return "pooled" if int(samples) == 1 else "sampled"

    def __init__(self, scene: Scene, elements, sun, chunk: int = defaults.RAYCAST.engine_chunk_points,
                 strata: int = defaults.RAYCAST.element_strata, samples: int = 1, quality: str = "high"):
        from skypoint.light.sampling import class_directions, element_offsets, model_corner, strata_directions

        self.rays = ray_caster(scene, quality=quality)
        self.corner = model_corner(scene)   # the sampling patterns' zero: the same wherever the model lies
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
        # a fixed scramble of the stratum classes (see sampling_start)
        self.class_order = np.random.default_rng(3).permutation(strata).astype(np.float32)

    @property
    def fused(self) -> bool:
        """Whether a chunk's pooled residual can be cast in one compiled packet
        loop (skypoint/light/pooled.py pooled_cast): the embree engine, one sample."""
        return self.rays.packets is not None and self.samples == 1

    def order(self, points: np.ndarray) -> np.ndarray:
        """Permutation of a chunk's points (in Morton order) into blocks of BLOCK
        points, by stratum class inside a block, so a run of rays shares a direction."""
        from skypoint.light.sampling import point_hash

        cls = (point_hash(points, self.corner) % np.uint32(self.strata)).astype(np.int64)
        groups = (np.arange(len(points)) // BLOCK) * self.strata + cls
        return np.argsort(groups, kind="stable")

    def ray_inputs(self, points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(point hash (N,) uint32, stratum class (N,) int64, ray origins (N, 3) float32) of a chunk."""
        from skypoint.light.sampling import point_hash

        h = point_hash(points, self.corner)
        return h, (h % np.uint32(self.strata)).astype(np.int64), offset_origins(points, normals)

    def geometries(self, origins: np.ndarray, normals: np.ndarray, cls: np.ndarray) -> tuple[RayGeometry, ...]:
        """One RayGeometry per visibility sample (its jittered directions) of a chunk's rays."""
        return tuple(ray_geometry(origins, normals, self.strata_dirs[k], cls, self.straddle, self.representative)
                     for k in range(self.samples))

    def sun_visibility(self, origins: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(N,) float32 sun visibility in [0, 1] (0 facing away, or without a sun)."""
        if self.sun is None:
            return np.zeros(len(origins), np.float32)
        lit = normals @ self.sun.direction.astype(np.float32) > 0
        return self.rays.sun(origins, self.sun.direction, lit)

    @staticmethod
    def _hash_start(h: np.ndarray) -> np.ndarray:
        """(N,) float32 in [0, 1) from hash bits independent of the stratum class."""
        return ((h >> np.uint32(8)).astype(np.float32) / np.float32(2**24)).astype(np.float32)

    def sampling_start(self, h: np.ndarray, cls: np.ndarray) -> np.ndarray:
        """(N,) float32 in [0, 1): where each point's systematic sampling of its
        dropped elements starts. Points of one stratum class (runs in self.order)
        start within 1/S of each other, so they sample mostly the same elements
        and a packet keeps one direction; the classes' starts are scrambled
        (a fixed permutation) so an element is not sampled by a run of
        neighbouring strata only."""
        return ((self.class_order[cls] + self._hash_start(h)) / np.float32(self.strata)).astype(np.float32)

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
            thr = threshold[idx].astype(np.float32)
            et[et < thr[None, :]] = 0.0
            _, cls, origins = self.ray_inputs(points[idx], nf)
            self.rays.shade(et, self.geometries(origins, nf, cls))
            vis[idx], sun[idx] = (et.T @ self.colour).astype(np.float64), self.sun_visibility(origins, nf)
            if progress is not None:
                progress(min(s + self.chunk, n))
        return vis, sun
