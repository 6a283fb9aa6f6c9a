"""The ray engines, one class each with the same methods (occluded, buffer,
sun, shade, visible_fraction), picked by name in ray_caster: "embree"
(Embree 4's 16-ray packets, skypoint/light/embree.py; the rays are built
inside the packet loop) and "open3d" (open3d's RaycastingScene; the rays are
written to a buffer by compiled loops, skypoint/light/ray_kernels.py). Both
are Embree BVHs and give the same answers. See docs/visibility.md#raycast.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from skypoint.errors import InputError
from skypoint.light.ray_kernels import RayGeometry, count_pairs, element_rays, scale_pairs
from skypoint.scene import Scene


class _Rays:
    """What both engines share: a reused ray buffer and the sun's rays."""

    name = ""
    #: The EmbreeScene whose packets compiled loops trace themselves (None: rays go through occluded()).
    packets = None

    def __init__(self) -> None:
        self._rays: np.ndarray | None = None

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        raise NotImplementedError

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


class EmbreeRays(_Rays):
    """Occlusion through Embree's packets; quality: the BVH build, "high" (many
    rays) or "medium" (a fast build for a few million rays)."""

    name = "embree"

    def __init__(self, scene: Scene, nthreads: int = 0, quality: str = "high"):
        from skypoint.light.embree import EmbreeScene

        super().__init__()
        self.scene = EmbreeScene(np.ascontiguousarray(scene.vertices, np.float32), scene.triangles, quality=quality)
        self.packets = self.scene

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        if len(rays) == 0:
            return np.zeros(0, bool)
        return self.scene.occluded(rays)

    def _counts(self, et: np.ndarray, geometries: Sequence[RayGeometry]) -> np.ndarray:
        count = np.zeros(et.shape, np.uint8)
        for geometry in geometries:
            self.scene.element_visibility(et, geometry, count)
        return count

    def shade(self, et: np.ndarray, geometries: Sequence[RayGeometry]) -> None:
        """et (n, N) float32 *= each nonzero pair's visible fraction, in place:
        one ray per pair for each RayGeometry (a sample's directions)."""
        count = self._counts(et, geometries)
        et *= count if len(geometries) == 1 else count * np.float32(1.0 / len(geometries))

    def visible_fraction(self, et: np.ndarray, geometries: Sequence[RayGeometry]) -> np.ndarray:
        """(n, N) float32: each nonzero pair's visible fraction of its rays (shade's), 0 elsewhere."""
        return self._counts(et, geometries) * np.float32(1.0 / len(geometries))


class Open3dRays(_Rays):
    """Occlusion through open3d's RaycastingScene, the rays written to a buffer."""

    name = "open3d"

    def __init__(self, scene: Scene, nthreads: int = 0, quality: str = "high"):
        import open3d as o3d

        super().__init__()
        self.nthreads = nthreads
        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(scene.vertices, np.float32)),
                                 o3d.core.Tensor(np.ascontiguousarray(scene.triangles, np.uint32)))

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit anything?"""
        if len(rays) == 0:
            return np.zeros(0, bool)
        t = self._o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays))
        hit = self.scene.test_occlusions(t, tnear=0.0, tfar=np.inf, nthreads=self.nthreads).numpy()
        return hit.view(bool) if hit.dtype.itemsize == 1 else hit.astype(bool)

    def shade(self, et: np.ndarray, geometries: Sequence[RayGeometry]) -> None:
        """et (n, N) float32 *= each nonzero pair's visible fraction, in place:
        one ray per pair for each RayGeometry (a sample's directions)."""
        offsets = count_pairs(et)
        rays = self.buffer(int(offsets[-1]))
        element_rays(et, offsets, geometries[0], rays)
        if len(geometries) == 1:
            scale_pairs(et, offsets, ~self.occluded(rays))
            return
        vis = (~self.occluded(rays)).astype(np.float32)
        for geometry in geometries[1:]:
            element_rays(et, offsets, geometry, rays)
            vis += ~self.occluded(rays)
        vis /= len(geometries)
        scale_pairs(et, offsets, vis)

    def visible_fraction(self, et: np.ndarray, geometries: Sequence[RayGeometry]) -> np.ndarray:
        """(n, N) float32: each nonzero pair's visible fraction of its rays (shade's), 0 elsewhere."""
        shaded = et.copy()
        self.shade(shaded, geometries)
        return np.divide(shaded, et, out=np.zeros_like(et), where=et != 0.0)


#: The ray engines by name.
RAY_ENGINES: dict[str, type[_Rays]] = {"embree": EmbreeRays, "open3d": Open3dRays}


def ray_engine() -> str:
    """"embree" where its library is installed, else "open3d";
    SKYPOINT_RAY_ENGINE=open3d|embree forces one (anything else, or embree
    without its library, is an InputError)."""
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


def ray_caster(scene: Scene, nthreads: int = 0, engine: str | None = None, quality: str = "high") -> _Rays:
    """Occlusion queries against one scene's triangles by the engine of that
    name (None: ray_engine()); quality: the embree engine's BVH build."""
    engine = engine or ray_engine()
    if engine not in RAY_ENGINES:
        raise ValueError(f"engine must be one of {', '.join(RAY_ENGINES)}, got {engine!r}")
    return RAY_ENGINES[engine](scene, nthreads=nthreads, quality=quality)
