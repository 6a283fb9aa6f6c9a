"""Relit against direct light at the same points: what the relight tests and
bench/relight.py compare (docs/relight.md#cells).

The direct reference is the illuminance engine with every element (no LOD)
and several jittered rays per element (raycast); the relit light is the
stored-basis visibility (sky_visibility.cell_visibility) through the relight
kernel, with the sun from the same one ray per point.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.light.relight_kernel import relight_points, sky_light
from skypoint.light.sky_basis import SkyBasis
from skypoint.light.sky_visibility import cell_visibility, sun_visible


@dataclass(frozen=True)
class Light:
    """sky_lux, sun_lux (N,) float64 lux at N points."""

    sky_lux: np.ndarray
    sun_lux: np.ndarray


def direct_light(scene, sky, points: np.ndarray, normals: np.ndarray, elements: int = 471,
                 samples: int = 16) -> Light:
    """A direct colouring's light without LOD: `elements` sky elements, `samples` rays each per point."""
    from skypoint.backends import compute_illuminance
    from skypoint.sky import split_sky

    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    r = compute_illuminance(scene, split_sky(sky, elements=elements), sun, np.asarray(points, np.float64),
                            np.asarray(normals, np.float64), None, backend="raycast", samples=samples)
    return Light(np.asarray(r.sky_lux, np.float64), np.asarray(r.sun_lux, np.float64))


@dataclass(frozen=True)
class ConvergedRays:
    """The brute-force reference neither method's discretisation shares: per
    point, zones x sectors jittered rays stratified in (cos Z, azimuth) over
    the whole hemisphere (equal solid angle each); kept are those in front of
    the point's plane that reach the sky. Sky-independent: sky_lux weighs
    them by any sky.

    directions (M, 3) float64, cos (M,) float64 (with the normal), point (M,) int64, n points, d_omega sr a ray.
    """

    directions: np.ndarray
    cos: np.ndarray
    point: np.ndarray
    n: int
    d_omega: float

    def sky_lux(self, sky) -> np.ndarray:
        """(n,) float64 sum over each point's seen rays of L(w) max(0, n . w) d_omega."""
        return np.bincount(self.point, sky.luminance(self.directions) * self.cos, minlength=self.n) * self.d_omega


def converged_rays(scene, points: np.ndarray, normals: np.ndarray, zones: int = 64, sectors: int = 256,
                   seed: int = 0, rays=None) -> ConvergedRays:
    """ConvergedRays of points (local positions (N, 3), unit normals (N, 3))."""
    from skypoint.light.rays import ray_caster
    from skypoint.light.raycast import offset_origins

    rays = rays if rays is not None else ray_caster(scene)
    rng = np.random.default_rng(seed)
    points, normals = np.asarray(points, np.float64), np.asarray(normals, np.float64)
    origins = offset_origins(points, normals)
    dirs, coss, owner = [], [], []
    for i in range(len(points)):
        mu = ((np.arange(zones)[:, None] + rng.uniform(size=(zones, sectors))) / zones).ravel()
        az = (2.0 * np.pi * (np.arange(sectors)[None, :] + rng.uniform(size=(zones, sectors))) / sectors).ravel()
        sz = np.sqrt(1.0 - mu * mu)
        w = np.stack([sz * np.sin(az), sz * np.cos(az), mu], axis=1)
        cos = w @ normals[i]
        keep = cos > 0
        r = np.empty((int(keep.sum()), 6), np.float32)
        r[:, :3], r[:, 3:] = origins[i], w[keep]
        seen = ~rays.occluded(r)
        dirs.append(w[keep][seen]), coss.append(cos[keep][seen]), owner.append(np.full(int(seen.sum()), i))
    return ConvergedRays(np.concatenate(dirs), np.concatenate(coss), np.concatenate(owner).astype(np.int64),
                         len(points), 2.0 * np.pi / (zones * sectors))


def visibility_of(scene, basis: SkyBasis, points: np.ndarray, normals: np.ndarray, rays=None) -> np.ndarray:
    """The stored visibility bytes (N, bytes_per_point) of points, as `skypoint visibility` computes them."""
    from skypoint.light.rays import ray_caster
    from skypoint.light.sampling import model_corner, point_hash

    rays = rays if rays is not None else ray_caster(scene)
    p = np.asarray(points, np.float64)
    return cell_visibility(rays, basis, p, normals, point_hash(p, model_corner(scene)))


def relit_light(scene, sky, basis: SkyBasis, vis: np.ndarray, points: np.ndarray, normals: np.ndarray,
                rays=None) -> Light:
    """The relit light of points from their stored visibility `vis`."""
    from skypoint.light.rays import ray_caster

    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    lit = None
    if sun is not None:
        rays = rays if rays is not None else ray_caster(scene)
        lit = sun_visible(rays, np.asarray(points, np.float64), normals, sun)
    s, u, _ = relight_points(vis, normals, np.ones((len(vis), 3), np.float32), sky_light(sky, basis), lit)
    return Light(s.astype(np.float64), u.astype(np.float64))


def errors(relit: np.ndarray, direct: np.ndarray, floor: float) -> dict:
    """mean |dE| / mean E (the relit light's error, weighted as the eye sees
    it: in lux, over the mean), p95 of |dE| / E over points with E above
    `floor` lux (a relative error means nothing at black), and the bias."""
    relit, direct = np.asarray(relit, np.float64), np.asarray(direct, np.float64)
    d = relit - direct
    keep = direct > floor
    rel = np.abs(d[keep]) / direct[keep]
    return {"mean_rel": float(np.abs(d).mean() / max(direct.mean(), 1e-300)),
            "p95_rel": float(np.percentile(rel, 95)) if rel.size else 0.0,
            "bias_rel": float(d.mean() / max(direct.mean(), 1e-300))}


def lit_disagreement(relit_sun: np.ndarray, direct_sun: np.ndarray) -> float:
    """Fraction of points lit by the sun in one and shadowed in the other."""
    return float(np.mean((np.asarray(relit_sun) > 0) != (np.asarray(direct_sun) > 0)))
