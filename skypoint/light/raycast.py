"""Exact visibility by ray casting (open3d's Embree RaycastingScene): the
reference backend, and the one `auto` picks on a software GL renderer.

Rays are cast element-major (all points of a chunk towards one element, then
the next) so consecutive rays are nearly parallel and Embree's traversal stays
coherent; open3d spreads each batch over every core. The (point, element)
pairs of a chunk are one flat index into its (n, N) energy array; the ray
buffer is written by compiled loops (skypoint/light/ray_kernels.py) and cast
in one Embree call per chunk (~3M rays); hits zero the occluded energies in
place and one matrix product gives the RGB sum. Embree's traversal is then
~75 % of the time (15-18 M rays/s on 2 cores; misses are cheaper than hits).
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.light.ray_kernels import count_pairs, drop_below, element_rays, pair_rays, scale_pairs
from skypoint.scene import Scene


#: Points per spatial block inside which rays are grouped by stratum class:
#: small enough that consecutive rays start close together (Embree's packets
#: stay coherent: 3x faster than random order), large enough that each
#: (element, block, class) run holds ~16 rays of one direction.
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
        self._rays: np.ndarray | None = None

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        if len(rays) == 0:
            return np.zeros(0, bool)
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
                   offset: float = defaults.RAY_ORIGIN_OFFSET_M) -> np.ndarray:
    """(N, 3) float32 ray origins moved `offset` m along the normals."""
    return (np.asarray(points, np.float64) + offset * np.asarray(normals, np.float64)).astype(np.float32)


class RaycastBackend:
    """The engine's raycast backend: sky visibility sums and sun visibility."""

    def __init__(self, scene: Scene, elements, sun, chunk: int = defaults.ENGINE_CHUNK_POINTS,
                 strata: int = defaults.ELEMENT_STRATA, samples: int = 1, cells=None,
                 cell_stride: int = defaults.LOD_CELL_RAY_STRIDE):
        from skypoint.light.sampling import class_directions, element_offsets, strata_directions

        self.rays = RaycastVisibility(scene)
        self.sun = sun
        self.chunk, self.samples = chunk, int(samples)
        self.strata = strata
        if not 1 <= self.samples <= strata:
            raise ValueError(f"samples per element must be 1..{strata}, got {samples}")
        self.vectors = (elements.directions * elements.energy[:, None]).astype(np.float32)
        self.colour = np.asarray(elements.colour, np.float32)
        self.table = strata_directions(elements, strata)
        self.representative = np.asarray(elements.directions, np.float32)
        # (samples, n, S, 3) -> per sample (n, S, 3): direction of element i for class c
        self.strata_dirs = np.ascontiguousarray(
            class_directions(self.table, element_offsets(len(elements), strata), self.samples))
        cos_r = np.einsum("nsk,nk->ns", self.table, self.representative).min(axis=1)
        spread = np.sqrt(np.clip(1.0 - cos_r.astype(np.float64) ** 2, 0.0, 1.0)) + 1e-6
        # E_i below this may come from an element straddling the point's plane
        self.straddle = (np.linalg.norm(self.vectors, axis=1) * spread).astype(np.float32)
        self.cells = cells
        self.cell_stride = int(cell_stride)

    def order(self, points: np.ndarray) -> np.ndarray:
        """Permutation of a chunk's points (in Morton order) into blocks of BLOCK
        points, by stratum class inside a block, so a run of rays shares a direction."""
        from skypoint.light.sampling import point_hash

        cls = (point_hash(points) % np.uint32(self.strata)).astype(np.int64)
        groups = (np.arange(len(points)) // BLOCK) * self.strata + cls
        return np.argsort(groups, kind="stable")

    def chunk_visibility(self, points: np.ndarray, normals: np.ndarray, et: np.ndarray,
                         thr: np.ndarray, share: np.ndarray | None = None) -> dict:
        """Shadowed sums for one chunk of N points (ordered by self.order).

        points (N, 3) float64, normals (N, 3) float32 unit; et (n, N) float32 the
        unshadowed E_i (lux), overwritten; thr (N,) float32: an element is
        evaluated iff E_i >= thr (0: all). Returns float64 arrays: "vis" (N, 3)
        sum_i H_i E_i colour_i over the evaluated elements, "eval" (N, 3) the same
        unshadowed, "all" (N, 3) sum over every element, "cells" (N, 3) the dropped
        energy weighted by each coarse cell's visibility (None without cells),
        and "sun" (N,) sun visibility in [0, 1]. share: (N,) int group of each
        point for the cell estimate (None: every point its own group).
        """
        from skypoint.light.sampling import point_hash

        n_el, n_pts = et.shape
        h = point_hash(points)
        cls = (h % np.uint32(self.strata)).astype(np.int64)
        origins = offset_origins(points, normals)
        out = {"all": (et.T @ self.colour).astype(np.float64)}
        dropped = None
        lod = bool(np.any(thr > 0))
        if lod:
            cells = self.cells
            dropped = drop_below(et, thr, None if cells is None else cells.cell, 0 if cells is None else len(cells))
            out["eval"] = (et.T @ self.colour).astype(np.float64)
        else:
            out["eval"] = out["all"]
        offsets = count_pairs(et)
        m_el = int(offsets[-1])
        # coarse-cell rays for the dropped energy, shared inside small groups
        cell = None
        if dropped is not None:
            cell = self._cell_rays(dropped, share, h)   # (C, N) dropped lux
        m = m_el + (0 if cell is None else len(cell["lin"]))
        rays = self.rays.buffer(m)
        element_rays(et, offsets, origins, normals, self.strata_dirs[0], cls, self.straddle,
                     self.representative, rays[:m_el])
        if cell is not None and len(cell["lin"]):
            pair_rays(cell["lin"], n_pts, origins, normals, self.cells.table, cell["cls"], rays[m_el:])
        if self.samples == 1:
            hit = self.rays.occluded(rays)
            scale_pairs(et, offsets, ~hit[:m_el])
        else:
            vis = (~self.rays.occluded(rays)).astype(np.float32)
            for k in range(1, self.samples):
                element_rays(et, offsets, origins, normals, self.strata_dirs[k], cls, self.straddle,
                             self.representative, rays[:m_el])
                vis[:m_el] += ~self.rays.occluded(rays[:m_el])
            vis[:m_el] /= self.samples
            scale_pairs(et, offsets, vis[:m_el])
            hit = vis < 0.5        # cell rays: cast once, with the first sample
        out["vis"] = (et.T @ self.colour).astype(np.float64)
        if cell is not None:
            out["cells"] = self._cell_residual(cell, ~hit[m_el:])
        else:
            out["cells"] = None
        if self.sun is not None:
            lit = normals @ self.sun.direction.astype(np.float32) > 0
            out["sun"] = self.rays.sun(origins, self.sun.direction, lit)
        else:
            out["sun"] = np.zeros(n_pts, np.float32)
        return out

    def _cell_rays(self, cell_r: np.ndarray, share: np.ndarray | None, h: np.ndarray) -> dict:
        """Which (cell, point) pairs cast a ray for the dropped energy cell_r (C, N).

        Points of one share group (nearby, similar normals) pool their cell rays:
        the k-th point of a group of g casts towards cells c with c = k (mod
        min(g, stride)), so each (group, cell) holding dropped energy gets about
        g / stride rays and a point casts C / stride instead of C.
        """
        n_c, n_pts = cell_r.shape
        if share is None:
            grp, stride = np.arange(n_pts), 1
        else:
            _, grp = np.unique(share, return_inverse=True)
            stride = self.cell_stride
        n_g = int(grp.max()) + 1
        size = np.bincount(grp, minlength=n_g)
        first = np.concatenate([[0], np.cumsum(size)[:-1]])
        by_grp = np.argsort(grp, kind="stable")
        rank = np.empty(n_pts, np.int64)
        rank[by_grp] = np.arange(n_pts) - first[grp[by_grp]]
        k = np.minimum(size[grp], stride)                                  # (N,)
        key = np.arange(n_c)[:, None] * n_g + grp[None, :]                 # (C, N) (cell, group)
        have = np.bincount(key.ravel(), weights=(cell_r > 0).ravel(), minlength=n_c * n_g) > 0
        cast = ((np.arange(n_c)[:, None] % k[None, :]) == (rank % k)[None, :]) & have[key]
        lin = np.flatnonzero(cast)
        cls = ((h >> np.uint32(8)) % np.uint32(self.cells.table.shape[1])).astype(np.int64)
        return {"r": cell_r, "key": key, "lin": lin, "cls": cls, "n": n_c * n_g}

    def _cell_residual(self, cell: dict, visible: np.ndarray) -> np.ndarray:
        """(N, 3) float64 dropped energy times the group's visible fraction per cell."""
        keys = cell["key"].ravel()[cell["lin"]]
        hits = np.bincount(keys, weights=visible, minlength=cell["n"])
        count = np.bincount(keys, minlength=cell["n"])
        frac = (hits / np.maximum(count, 1)).astype(np.float32)
        res = cell["r"] * frac[cell["key"]]
        return (res.T @ self.cells.colour.astype(np.float32)).astype(np.float64)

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
