"""Interreflection: the light surfaces reflect onto each other, on top of the
direct sky + sun light (which stays the paper's, skypoint/light/illuminance.py).

    bounce = Interreflection(scene, sky, bounces=1)
    indirect_lux = bounce.indirect(points, normals)      # (N,) lux
    bounce.close()

Every surface is Lambertian: a surface of albedo rho under illuminance E has
radiance rho E / pi, so a point gathering cosine-weighted rays receives
E_ind = mean over its rays of rho E at what each ray hits (0 for rays that
reach the sky: the sky's own light is the direct part).

Where the reflected light comes from is an irradiance cache over the whole
scene, not over the points: every triangle is split into patches of about
defaults.BOUNCE.patch_spacing_m (skypoint/light/bounce_kernels.py), both sides
of each lit by the existing IlluminanceEngine (raycast, a coarse sky of
defaults.BOUNCE.patch_elements elements, the sun exact), so surfaces no frame
saw reflect light too. Bounce b > 1 first gathers at the patches themselves
(patch_rays each; the hit patches are kept, so each further bounce is one
sparse sum, never a points x points matrix), then the points gather once
from the patches' total light. The cost is the patches' direct light and
gathers (bounded by max_patches) plus gather_rays rays per point, cast in
chunks. See docs/interreflection.md.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.light import bounce_kernels as kernels
from skypoint.light.raycast import offset_origins
from skypoint.scene import Scene


def check_bounces(bounces: int, source: str | None = "--bounces") -> int:
    """bounces as an int in 0..defaults.BOUNCE.max_bounces, else InputError naming `source`."""
    top = defaults.BOUNCE.max_bounces
    if isinstance(bounces, bool) or not isinstance(bounces, (int, np.integer)) or not 0 <= bounces <= top:
        raise InputError(f"bounces must be a whole number from 0 (direct light only) to {top} (each bounce "
                         f"beyond carries under 1e-4 of the light at city albedos), got {bounces!r}", source)
    return int(bounces)


@dataclass(frozen=True)
class Patches:
    """A regular split of every triangle (bounce_kernels' layout).

    level: (T,) int64 splits per edge; offset: (T,) int64 first slot of each
    triangle; centres: (S, 3) float64 m, each slot's centroid (valid slots);
    valid: (S,) bool; triangle: (S,) int64 the slot's triangle; spacing: m.
    """

    level: np.ndarray
    offset: np.ndarray
    centres: np.ndarray
    valid: np.ndarray
    triangle: np.ndarray
    spacing: float

    @property
    def n_patches(self) -> int:
        """Patches per side (valid slots)."""
        return int(self.valid.sum())


def surface_patches(scene: Scene, spacing: float = defaults.BOUNCE.patch_spacing_m,
                    max_patches: int = defaults.BOUNCE.max_patches,
                    max_level: int = defaults.BOUNCE.max_patch_level) -> Patches:
    """Split each triangle ceil(longest edge / spacing) times per edge (1..max_level),
    the spacing grown until the patches are at most max_patches (or one a triangle)."""
    c = scene.corners
    edge = np.max(np.linalg.norm(c[:, [1, 2, 0]] - c, axis=2), axis=1)
    while True:
        level = np.clip(np.ceil(edge / spacing), 1, max_level).astype(np.int64)
        if int(np.sum(level * level)) <= max_patches or np.all(level == 1):
            break
        spacing *= 1.25
    slots = 2 * level * level
    offset = np.concatenate([[0], np.cumsum(slots)[:-1]]).astype(np.int64)
    uv, valid = kernels.patch_centres(level, offset, int(slots.sum()))
    tri = np.repeat(np.arange(len(level)), slots)
    centres = c[tri, 0] + uv[:, :1] * (c[tri, 1] - c[tri, 0]) + uv[:, 1:] * (c[tri, 2] - c[tri, 0])
    return Patches(level, offset, centres, valid, tri, float(spacing))


class Interreflection:
    """The patches' light for `bounces` bounces, then gathers at any points.

    scene, sky: a skypoint.sky.Sky (its sun lights the patches too).
    bounces: 1..defaults.BOUNCE.max_bounces (check_bounces).
    gather_rays, patch_rays: rays per point and per patch (squares: a side x side grid).
    patch_elements: sky elements of the patches' direct light.
    progress(stage): called with "patches", "direct", "bounce b" as the cache builds.
    """

    def __init__(self, scene: Scene, sky, bounces: int, *, gather_rays: int = defaults.BOUNCE.gather_rays,
                 patch_rays: int = defaults.BOUNCE.patch_rays,
                 spacing: float = defaults.BOUNCE.patch_spacing_m,
                 max_patches: int = defaults.BOUNCE.max_patches,
                 patch_elements: int = defaults.BOUNCE.patch_elements,
                 chunk: int = defaults.BOUNCE.chunk_points, seed: int = 0,
                 progress: Callable[[str], None] | None = None):
        import open3d as o3d

        from skypoint.light.illuminance import IlluminanceEngine
        from skypoint.sky import split_sky

        self.bounces = check_bounces(bounces, None)
        if self.bounces < 1:
            raise ValueError("Interreflection needs bounces >= 1")
        self.side = _grid_side(gather_rays, "gather_rays")
        self.patch_side = _grid_side(patch_rays, "patch_rays")
        self.chunk, self.seed = int(chunk), int(seed)
        self.scene = scene
        self._o3d = o3d
        self._rays = o3d.t.geometry.RaycastingScene()
        self._rays.add_triangles(o3d.core.Tensor(np.ascontiguousarray(scene.vertices, np.float32)),
                                 o3d.core.Tensor(np.ascontiguousarray(scene.triangles, np.uint32)))
        self.face_normals = scene.face_normals.astype(np.float32)
        self.rho = (np.asarray(scene.albedo, np.float64) @ REC709_LUMA).astype(np.float32)
        self.patches = p = surface_patches(scene, spacing, max_patches)
        if progress is not None:
            progress("patches")
        idx = np.flatnonzero(p.valid)
        fn = scene.face_normals[p.triangle[idx]]
        # both sides of every patch: front (the face normal) and back
        pts = np.concatenate([p.centres[idx], p.centres[idx]])
        nrm = np.concatenate([fn, -fn])
        sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
        engine = IlluminanceEngine(scene, split_sky(sky, elements=patch_elements), sun, samples=1)
        try:
            direct = engine.evaluate(pts, nrm)
        finally:
            engine.close()
        e_direct = np.zeros(2 * len(p.valid), np.float32)      # slot-side order: 2 slot + side
        e_direct[2 * idx] = direct.sky_lux[:len(idx)] + direct.sun_lux[:len(idx)]
        e_direct[2 * idx + 1] = direct.sky_lux[len(idx):] + direct.sun_lux[len(idx):]
        rho_slot = np.repeat(self.rho[p.triangle], 2)
        #: (2 S,) float32 rho x E_direct of each patch side (lux)
        self.direct_exitance = rho_slot * e_direct
        if progress is not None:
            progress("direct")
        exitance = self.direct_exitance
        if self.bounces > 1:
            # the hit patch sides of each patch side's rays, kept for every further bounce
            hits = np.concatenate([self._hits(pts[s:s + self.chunk], nrm[s:s + self.chunk], self.patch_side,
                                              seed + 1 + s) for s in range(0, len(pts), self.chunk)])
            k = self.patch_side ** 2
            for b in range(1, self.bounces):
                e_ind = np.zeros(len(pts))
                kernels.gather_mean(hits, exitance, k, e_ind)
                total = e_direct.copy()
                total[2 * idx] += e_ind[:len(idx)]
                total[2 * idx + 1] += e_ind[len(idx):]
                exitance = (rho_slot * total).astype(np.float32)
                if progress is not None:
                    progress(f"bounce {b}")
        #: (2 S,) float32 rho x (E_direct + the first bounces - 1 bounces) of each patch side: what points gather
        self.exitance = exitance

    def _hits(self, points: np.ndarray, normals: np.ndarray, side: int, seed: int) -> np.ndarray:
        """(N side^2,) int64 patch side each gather ray hits (-1: the sky)."""
        n = len(points)
        rays = np.empty((n * side * side, 6), np.float32)
        shifts = np.random.default_rng(seed).random((n, 2))
        kernels.gather_rays(offset_origins(points, normals), np.asarray(normals, np.float32), shifts, side, rays)
        ans = self._rays.cast_rays(self._o3d.core.Tensor.from_numpy(rays))
        prim = ans["primitive_ids"].numpy()
        uv = ans["primitive_uvs"].numpy()
        out = np.empty(len(rays), np.int64)
        kernels.hit_slots(rays, prim, uv, self.face_normals, self.patches.level, self.patches.offset, out)
        return out

    def indirect(self, points: np.ndarray, normals: np.ndarray, seed: int | None = None) -> np.ndarray:
        """(N,) float64 interreflected illuminance (lux) at points (N, 3) m with unit normals (N, 3)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        normals = np.asarray(normals, np.float64).reshape(-1, 3)
        out = np.zeros(len(points))
        k = self.side ** 2
        seed = self.seed if seed is None else int(seed)
        for s in range(0, len(points), self.chunk):
            hits = self._hits(points[s:s + self.chunk], normals[s:s + self.chunk], self.side, seed + s)
            part = np.zeros(len(hits) // k)
            kernels.gather_mean(hits, self.exitance, k, part)
            out[s:s + len(part)] = part
        return out

    def close(self) -> None:
        """Drop the ray scene (idempotent)."""
        self._rays = None


def _grid_side(rays: int, name: str) -> int:
    side = int(round(np.sqrt(rays)))
    if side < 1 or side * side != rays:
        raise ValueError(f"{name} must be a square (a side x side grid), got {rays}")
    return side
