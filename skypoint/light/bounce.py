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
defaults.BOUNCE.patch_spacing_m (skypoint/light/bounce_kernels.py), and a
patch side a gather ray hits is lit, once, by the existing IlluminanceEngine
(raycast, a coarse sky of defaults.BOUNCE.patch_elements elements, the sun
exact). So any surface a point sees reflects light, whether a frame saw it
or not, and only the patches some ray hits cost anything (the ground of a
city stays fine-grained where it meets the walls). Bounces b > 1 gather at
the hit patches themselves (patch_rays each, kept: each patch's rays are
cast once for all bounces), recursively; there is no points x points (or
patches x patches) matrix, only per-patch lists of patch_rays hits. The
points' rays are cast in chunks. See docs/interreflection.md.
"""
from __future__ import annotations

from dataclasses import dataclass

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
    triangle; n_slots: slots in all (2 level^2 a triangle); spacing: the
    patch size it was made for (m).
    """

    level: np.ndarray
    offset: np.ndarray
    n_slots: int
    spacing: float

    def triangle_of(self, slots: np.ndarray) -> np.ndarray:
        """(M,) int64 triangle of each slot."""
        return np.searchsorted(self.offset, slots, side="right") - 1


def surface_patches(scene: Scene, spacing: float = defaults.BOUNCE.patch_spacing_m,
                    max_slots: int = defaults.BOUNCE.max_slots,
                    max_level: int = defaults.BOUNCE.max_patch_level) -> Patches:
    """Split each triangle ceil(longest edge / spacing) times per edge (1..max_level),
    the spacing grown until the slots are at most max_slots (or one patch a triangle)."""
    c = scene.corners
    edge = np.max(np.linalg.norm(c[:, [1, 2, 0]] - c, axis=2), axis=1)
    while True:
        level = np.clip(np.ceil(edge / spacing), 1, max_level).astype(np.int64)
        if int(np.sum(2 * level * level)) <= max_slots or np.all(level == 1):
            break
        spacing *= 1.25
    slots = 2 * level * level
    offset = np.concatenate([[0], np.cumsum(slots)[:-1]]).astype(np.int64)
    return Patches(level, offset, int(slots.sum()), float(spacing))


#: Per-slot-side shifts of the patches' stratified gather grids: the R2
#: sequence's irrational steps, so each patch's rays are fixed by its slot.
_R2 = np.array([0.7548776662466927, 0.5698402909980532])


class Interreflection:
    """The light of `bounces` bounces gathered at any points, from a patch cache filled as rays hit it.

    scene, sky: a skypoint.sky.Sky (its sun lights the patches too).
    bounces: 1..defaults.BOUNCE.max_bounces (check_bounces).
    gather_rays, patch_rays: rays per point and per patch (squares: a side x side grid).
    patch_elements: sky elements of the patches' direct light.
    """

    def __init__(self, scene: Scene, sky, bounces: int, *, gather_rays: int = defaults.BOUNCE.gather_rays,
                 patch_rays: int = defaults.BOUNCE.patch_rays,
                 spacing: float = defaults.BOUNCE.patch_spacing_m,
                 max_slots: int = defaults.BOUNCE.max_slots,
                 patch_elements: int = defaults.BOUNCE.patch_elements,
                 chunk: int = defaults.BOUNCE.chunk_points, seed: int = 0):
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
        self._corners = np.ascontiguousarray(scene.corners, np.float64)
        rho = (np.asarray(scene.albedo, np.float64) @ REC709_LUMA).astype(np.float32)
        self.patches = surface_patches(scene, spacing, max_slots)
        n = 2 * self.patches.n_slots                       # slot-sides: 2 slot + side (1: the back)
        self._rho = np.repeat(rho[self.patches.triangle_of(np.arange(self.patches.n_slots))], 2)
        #: (2 S,) float32 E_direct of each patch side (lux), NaN until a ray hits it
        self.direct = np.full(n, np.nan, np.float32)
        #: value[d]: (2 S,) float32 rho x (E_direct + d bounces) of each patch side, NaN until needed
        self.value = [np.full(n, np.nan, np.float32) for _ in range(self.bounces)]
        self._hit_row = np.full(n, -1, np.int32)
        self._hit_rows = np.empty((0, self.patch_side ** 2), np.int64)
        # sky None: the gathers only (skypoint/light/bounce_relight.py lights them for any sky)
        sun = None if sky is None or sky.sun is None or sky.sun.direct_normal_illuminance <= 0 else sky.sun
        self._engine = None if sky is None else IlluminanceEngine(scene, split_sky(sky, elements=patch_elements),
                                                                  sun, samples=1)

    @property
    def patches_lit(self) -> int:
        """Patch sides whose direct light the cache holds."""
        return int(np.count_nonzero(~np.isnan(self.direct)))

    def _centres(self, ss: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centroids (M, 3) and outward normals (M, 3) of slot-sides ss (M,)."""
        slots = ss // 2
        tri = self.patches.triangle_of(slots)
        pts = np.empty((len(ss), 3))
        kernels.slot_centres(slots, tri, self.patches.level, self.patches.offset, self._corners, pts)
        nrm = self.scene.face_normals[tri] * np.where(ss % 2 == 1, -1.0, 1.0)[:, None]
        return pts, nrm

    def centres(self, ss: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centroids (M, 3) m and outward unit normals (M, 3) of slot-sides ss (M,)."""
        return self._centres(np.asarray(ss, np.int64))

    def patch_hits(self, ss: np.ndarray) -> np.ndarray:
        """(M, patch_rays) int64 the slot-sides each patch side of ss (M,) sees (-1: the sky)."""
        return self._ensure_hits(np.asarray(ss, np.int64))

    def albedo(self, ss: np.ndarray) -> np.ndarray:
        """(M,) float32 luminance albedo of slot-sides ss."""
        return self._rho[np.asarray(ss, np.int64)]

    def _ensure_direct(self, ss: np.ndarray) -> None:
        todo = ss[np.isnan(self.direct[ss])]
        if len(todo):
            pts, nrm = self._centres(todo)
            light = self._engine.evaluate(pts, nrm)
            self.direct[todo] = light.sky_lux + light.sun_lux

    def _ensure_hits(self, ss: np.ndarray) -> np.ndarray:
        """(M, patch_rays) int64 the slot-sides each of ss's gather rays hit (cast once per patch side)."""
        todo = ss[self._hit_row[ss] < 0]
        if len(todo):
            pts, nrm = self._centres(todo)
            shifts = np.modf(todo[:, None] * _R2[None, :])[0]
            rows = np.concatenate([self._cast(pts[s:s + self.chunk], nrm[s:s + self.chunk], self.patch_side,
                                              shifts[s:s + self.chunk]).reshape(-1, self.patch_side ** 2)
                                   for s in range(0, len(todo), self.chunk)])
            self._hit_row[todo] = len(self._hit_rows) + np.arange(len(todo))
            self._hit_rows = np.concatenate([self._hit_rows, rows])
        return self._hit_rows[self._hit_row[ss]]

    def _ensure(self, ss: np.ndarray, d: int) -> None:
        """Fill value[d] at the unique slot-sides ss (recursively: bounce d needs d - 1 at the patches hit)."""
        todo = ss[np.isnan(self.value[d][ss])]
        if not len(todo):
            return
        self._ensure_direct(todo)
        e = self.direct[todo].astype(np.float64)
        if d > 0:
            hits = self._ensure_hits(todo)
            seen = np.unique(hits[hits >= 0])
            self._ensure(seen, d - 1)
            e_ind = np.zeros(len(todo))
            kernels.gather_mean(hits.ravel(), self.value[d - 1], self.patch_side ** 2, e_ind)
            e = e + e_ind
        self.value[d][todo] = self._rho[todo] * e

    def _cast(self, points: np.ndarray, normals: np.ndarray, side: int, shifts: np.ndarray) -> np.ndarray:
        """(N side^2,) int64 the slot-side each gather ray hits (-1: it left the scene)."""
        n = len(points)
        rays = np.empty((n * side * side, 6), np.float32)
        kernels.gather_rays(offset_origins(points, normals), np.asarray(normals, np.float32), shifts, side, rays)
        ans = self._rays.cast_rays(self._o3d.core.Tensor.from_numpy(rays))
        prim = ans["primitive_ids"].numpy()
        uv = ans["primitive_uvs"].numpy()
        out = np.empty(len(rays), np.int64)
        kernels.hit_slots(rays, prim, uv, self.face_normals, self.patches.level, self.patches.offset, out)
        return out

    def indirect(self, points: np.ndarray, normals: np.ndarray, triangles: np.ndarray | None = None,
                 seed: int | None = None) -> np.ndarray:
        """(N,) float64 interreflected illuminance (lux) at points (N, 3) m with unit normals (N, 3).

        triangles (N,): the triangle each point lies on (a database's points, a
        still's pixels): each takes the light gathered at its patch (the
        irradiance cache: one gather per patch side, however many points
        share it, and the same value for the database and a still); None
        (sensor points anywhere): each point gathers its own rays."""
        if triangles is not None:
            return self._cached(points, normals, triangles)
        points = np.asarray(points, np.float64).reshape(-1, 3)
        normals = np.asarray(normals, np.float64).reshape(-1, 3)
        out = np.zeros(len(points))
        k = self.side ** 2
        seed = self.seed if seed is None else int(seed)
        top = self.value[self.bounces - 1]
        for s in range(0, len(points), self.chunk):
            sl = slice(s, s + self.chunk)
            shifts = np.random.default_rng(seed + s).random((len(points[sl]), 2))
            hits = self._cast(points[sl], normals[sl], self.side, shifts)
            self._ensure(np.unique(hits[hits >= 0]), self.bounces - 1)
            part = np.zeros(len(hits) // k)
            kernels.gather_mean(hits, top, k, part)
            out[sl] = part
        return out

    def _cached(self, points: np.ndarray, normals: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """indirect of points on triangles: the light gathered (gather_rays) at
        the patch side each lies in (its side: its normal's), from the mean of
        this call's points in it: a point that was seen, not the patch's
        centre, which a neighbouring building may cover (row houses' party
        walls cut through patches). Gathered afresh in every call, so the
        result is a function of the call's points alone (a colouring batch
        gives the same light in this process, on any farm worker and after a
        resume); the patches' own light and hits are cached (they depend on
        the patch alone)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        ss = self.slot_sides(points, normals, triangles)
        need, which = np.unique(ss, return_inverse=True)
        count = np.bincount(which, minlength=len(need))
        mean = np.column_stack([np.bincount(which, points[:, a], len(need)) for a in range(3)]) / count[:, None]
        todo, origin = need, mean
        k = self.side ** 2
        top = self.value[self.bounces - 1]
        final = np.empty(len(todo), np.float32)
        for s in range(0, len(todo), self.chunk):
            part_ss = todo[s:s + self.chunk]
            hits = self.receiver_hits(part_ss, origin[s:s + self.chunk])
            self._ensure(np.unique(hits[hits >= 0]), self.bounces - 1)
            part = np.zeros(len(part_ss))
            kernels.gather_mean(hits, top, k, part)
            final[s:s + len(part_ss)] = part
        return final[which].astype(np.float64)

    def receiver_hits(self, ss: np.ndarray, origins: np.ndarray) -> np.ndarray:
        """(M gather_rays,) int64 the slot-sides hit by the gather rays of
        receivers ss (M,) (patch sides holding points) from origins (M, 3)."""
        _, nrm = self._centres(ss)
        return self._cast(origins, nrm, self.side, np.modf(ss[:, None] * _R2[None, :])[0])

    def slot_sides(self, points: np.ndarray, normals: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """(N,) int64 the patch side each point on triangles (N,) lies in (its normal's side)."""
        points = np.asarray(points, np.float64).reshape(-1, 3)
        tri = np.asarray(triangles, np.int64)
        c = self._corners[tri]
        e1, e2, w = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], points - c[:, 0]
        d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
        w1, w2 = (w * e1).sum(1), (w * e2).sum(1)
        det = np.maximum(d11 * d22 - d12 * d12, 1e-30)
        uv = np.column_stack([(d22 * w1 - d12 * w2) / det, (d11 * w2 - d12 * w1) / det]).astype(np.float32)
        rays = np.zeros((len(points), 6), np.float32)
        rays[:, 3:] = -np.asarray(normals, np.float32)        # a ray arriving at the point's side
        ss = np.empty(len(points), np.int64)
        kernels.hit_slots(rays, tri.astype(np.uint32), uv, self.face_normals, self.patches.level,
                          self.patches.offset, ss)
        return ss

    def close(self) -> None:
        """Release the ray scenes (idempotent)."""
        self._rays = None
        if self._engine is not None:
            self._engine.close()
            self._engine = None


def _grid_side(rays: int, name: str) -> int:
    side = int(round(np.sqrt(rays)))
    if side < 1 or side * side != rays:
        raise ValueError(f"{name} must be a square (a side x side grid), got {rays}")
    return side
