"""Exact visibility by ray casting (open3d's Embree RaycastingScene): the
reference backend, and the one `auto` picks on a software GL renderer.

Rays are cast element-major (all points of a chunk towards one element, then
the next) so consecutive rays are nearly parallel and Embree's traversal stays
coherent; open3d spreads each batch over every core.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.scene import Scene


#: Points per spatial block inside which rays are grouped by stratum class:
#: small enough that consecutive rays start close together (Embree's packets
#: stay coherent: 3x faster than random order), large enough that each
#: (element, block, class) run holds ~16 rays for np.repeat.
BLOCK = 256


class RaycastVisibility:
    """Visibility of sky elements and the sun from points, for one scene."""

    def __init__(self, scene: Scene, nthreads: int = 0):
        import open3d as o3d

        self._o3d = o3d
        self.nthreads = nthreads
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(scene.vertices, np.float32)),
                                 o3d.core.Tensor(np.ascontiguousarray(scene.triangles, np.uint32)))

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        if len(rays) == 0:
            return np.zeros(0, bool)
        t = self._o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays))
        return self.scene.test_occlusions(t, tnear=0.0, tfar=np.inf, nthreads=self.nthreads).numpy().astype(bool)

    def sky(self, origins: np.ndarray, normals: np.ndarray, groups: np.ndarray, group_class: np.ndarray,
            mask: np.ndarray,
            energy: np.ndarray, strata_dirs: np.ndarray, representative: np.ndarray,
            spread: np.ndarray, samples: int = 1) -> np.ndarray:
        """(n, N) float32 E_i * H_i (element-major) for the (point, element) pairs in
        `mask`, H_i the visible fraction of `samples` jittered rays per pair.

        origins: (N, 3) float32 offset points, sorted by `groups` (N,) int in 0..G-1
        (a small block of nearby points x the point's stratum class, so rays stay
        spatially coherent); group_class: (G,) class of each group; normals (N, 3)
        float32; mask: (N, n)
        bool pairs to evaluate; energy: (N, n) float32 E_i; strata_dirs: (samples,
        n, S, 3) float32 direction of element i for class c; representative:
        (n, 3); spread: (n,) sine of each element's angular radius in its table.
        """
        n_pts, n_el = mask.shape
        n_groups = len(group_class)
        mask_t = np.ascontiguousarray(mask.T)
        out = np.zeros((n_el, n_pts), np.float32)
        # pairs per (element, group): rays of one element and group share a
        # direction, so they are built by np.repeat (no per-pair gather)
        cuts = np.searchsorted(groups, np.arange(n_groups + 1))
        csum = np.zeros((n_el, n_pts + 1), np.int32)
        np.cumsum(mask_t, axis=1, dtype=np.int32, out=csum[:, 1:])
        counts = (csum[:, cuts[1:]] - csum[:, cuts[:-1]]).ravel()
        m = int(counts.sum())
        if m == 0:
            return out
        rays = self._buffer(m)
        view = rays.view("V12")                           # (m, 2): origin, direction
        view[:, 0] = np.broadcast_to(origins.view("V12")[:, 0], (n_el, n_pts))[mask_t]
        e_pairs = energy.T[mask_t] / np.float32(samples)
        # jittered directions behind the point's own plane (elements that straddle
        # it) would graze its own surface: those pairs use the element's direction
        el = np.repeat(np.arange(n_el, dtype=np.int32), mask_t.sum(axis=1))
        near = e_pairs * samples < self._norms[el] * spread[el]
        cand = np.flatnonzero(near)
        cand_pt = np.broadcast_to(np.arange(n_pts, dtype=np.int32), (n_el, n_pts))[mask_t][cand] if len(cand) else cand
        for k in range(samples):
            dirs = np.ascontiguousarray(strata_dirs[k][:, group_class])       # (n, G, 3)
            view[:, 1] = np.repeat(dirs.reshape(-1, 3).view("V12")[:, 0], counts)
            if len(cand):
                d = rays[cand, 3:]
                behind = np.einsum("ij,ij->i", d, normals[cand_pt]) <= 0.0
                rays[cand[behind], 3:] = representative[el[cand[behind]]]
            visible = ~self.occluded(rays)
            out[mask_t] += np.where(visible, e_pairs, np.float32(0.0))
        return out

    def _buffer(self, m: int) -> np.ndarray:
        """A reused (m, 6) float32 ray buffer (fresh pages cost as much as the rays)."""
        if getattr(self, "_rays", None) is None or len(self._rays) < m:
            self._rays = np.empty((m, 6), np.float32)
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
                   offset: float = defaults.RAY_ORIGIN_OFFSET_M) -> np.ndarray:
    """(N, 3) float32 ray origins moved `offset` m along the normals."""
    return (np.asarray(points, np.float64) + offset * np.asarray(normals, np.float64)).astype(np.float32)


class RaycastBackend:
    """The engine's raycast backend: sky visibility sums and sun visibility."""

    def __init__(self, scene: Scene, elements, sun, chunk: int = defaults.ENGINE_CHUNK_POINTS,
                 strata: int = defaults.ELEMENT_STRATA, samples: int = 1):
        from skypoint.light.sampling import class_directions, element_offsets, strata_directions

        self.rays = RaycastVisibility(scene)
        self.sun = sun
        self.chunk, self.samples = chunk, int(samples)
        if not 1 <= self.samples <= strata:
            raise ValueError(f"samples per element must be 1..{strata}, got {samples}")
        self.vectors = (elements.directions * elements.energy[:, None]).astype(np.float32)
        self.colour = np.asarray(elements.colour, np.float64)
        self.table = strata_directions(elements, strata)
        self.representative = np.asarray(elements.directions, np.float32)
        self.strata_dirs = class_directions(self.table, element_offsets(len(elements), strata), self.samples)
        cos_r = np.einsum("nsk,nk->ns", self.table, self.representative).min(axis=1)
        self.spread = np.sqrt(np.clip(1.0 - cos_r.astype(np.float64) ** 2, 0.0, 1.0)).astype(np.float32) + 1e-6
        self.rays._norms = np.linalg.norm(self.vectors, axis=1)

    def evaluate(self, points: np.ndarray, normals: np.ndarray, threshold: np.ndarray,
                 progress=None) -> tuple[np.ndarray, np.ndarray]:
        """vis_rgb (N, 3) float64 = sum_i H_i E_i colour_i over E_i >= threshold, and
        sun visibility (N,) float32 in [0, 1]."""
        from skypoint.light.sampling import point_hash

        n = len(points)
        vis = np.zeros((n, 3))
        sun = np.zeros(n, np.float32)
        classes_all = (point_hash(points) % np.uint32(self.table.shape[1])).astype(np.int64)
        for s in range(0, n, self.chunk):
            idx = np.arange(s, min(s + self.chunk, n))
            # points stay in Morton order by blocks of BLOCK; inside a block, by class
            block = (idx - s) // BLOCK
            groups = block * self.table.shape[1] + classes_all[idx]
            order = np.argsort(groups, kind="stable")
            idx, groups = idx[order], groups[order]
            group_class = np.arange(int(block.max() + 1) * self.table.shape[1]) % self.table.shape[1]
            nf = normals[idx].astype(np.float32)
            origins = offset_origins(points[idx], normals[idx])
            e = np.maximum(nf @ self.vectors.T, 0.0)
            mask = (e >= threshold[idx, None]) & (e > 0)
            he = self.rays.sky(origins, nf, groups, group_class, mask, e, self.strata_dirs,
                               self.representative, self.spread, self.samples)
            vis[idx] = he.T @ self.colour
            sl = idx
            if self.sun is not None:
                lit = normals[sl] @ self.sun.direction > 0
                sun[sl] = self.rays.sun(origins, self.sun.direction, lit)
            if progress is not None:
                progress(min(s + self.chunk, n))
        return vis, sun
