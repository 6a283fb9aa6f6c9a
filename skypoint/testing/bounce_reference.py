"""Interreflection against Radiance on grey geometry: the points and the
comparison the bounce tests and bench/bounce.py share.

The direct part comes from a converged IlluminanceEngine (2000 elements, 16
jittered rays each: as converged as the townscape's Radiance test holds it
to), so the difference measures the bounces: skypoint's sky_lux + sun_lux
+ indirect_lux against radiance.rtrace_bounces with the same albedos.
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from skypoint.scene import Scene

#: Radiance's relative differences are taken where it has at least this much
#: light (lux): a point no light reaches has no relative error.
MIN_LUX = 10.0
#: ... and where the direct light is at least this share of the open sky's
#: horizontal illuminance: below it a point sits in a closed gap (the
#: coincident party walls of row houses in the city models: a few of the
#: random points), which no camera sees and no database holds.
MIN_OPEN_SKY_SHARE = 0.01


def path_points(scene: Scene, path, n: int, seed: int = 0, stride: int = 8) -> tuple[np.ndarray, ...]:
    """n random surface points (N, 3), normals facing the camera (N, 3) and
    their triangles (N,) that the camera path sees."""
    from skypoint.light.viewpoints import points_from_path

    v = points_from_path(scene, path, stride=stride)
    pick = np.random.default_rng(seed).choice(len(v.points), min(n, len(v.points)), replace=False)
    return v.points[pick], v.normals[pick], v.triangle[pick]


def city_points(scene: Scene, n: int, seed: int = 0, half_width: float = 120.0) -> tuple[np.ndarray, ...]:
    """n random surface points (N, 3) with their front normals (N, 3) and
    triangles (N,) within half_width m of the scene's centre, a third each on
    walls (|n_z| < 0.3), on the ground or roofs facing up, and anywhere (by area)."""
    rng = np.random.default_rng(seed)
    c = scene.corners
    centre = 0.5 * (scene.bounds[0] + scene.bounds[1])
    mid = c.mean(axis=1)
    near = np.all(np.abs(mid[:, :2] - centre[:2]) < half_width, axis=1)
    nz = scene.face_normals[:, 2]
    out_p, out_n, out_t = [], [], []
    for mask in (near & (np.abs(nz) < 0.3), near & (nz > 0.7), near):
        w = scene.areas * mask
        t = rng.choice(len(w), n // 3 + (n % 3 if mask is near else 0), p=w / w.sum())
        r1, r2 = rng.random((2, len(t)))
        s = np.sqrt(r1)
        out_p.append(c[t, 0] * (1 - s)[:, None] + c[t, 1] * (s * (1 - r2))[:, None] + c[t, 2] * (s * r2)[:, None])
        out_n.append(scene.face_normals[t])
        out_t.append(t)
    return np.concatenate(out_p), np.concatenate(out_n), np.concatenate(out_t)


def grey(scene: Scene, albedo: float | None = None) -> Scene:
    """The scene with every albedo grey: its own luminance, or `albedo`."""
    from skypoint.constants import REC709_LUMA

    rho = scene.albedo @ REC709_LUMA if albedo is None else np.full(scene.n_triangles, float(albedo))
    return replace(scene, albedo=np.repeat(rho[:, None], 3, axis=1).astype(np.float32))


def compare_with_radiance(scene: Scene, sky, points: np.ndarray, normals: np.ndarray, bounces: int,
                          workdir: str | Path, divisions: int = 2048, triangles: np.ndarray | None = None,
                          radiance: np.ndarray | None = None, **bounce_options) -> dict:
    """skypoint's total light with `bounces` bounces against Radiance's at points (N, 3).

    triangles (N,): the points' triangles (Interreflection.indirect's patch
    cache), None: per-point gathers. radiance: Radiance's lux at the points
    from an earlier call (its "arrays"), to compare other settings without rerunning it.

    Returns median and p95 of |dE|/E (at the points MIN_LUX and
    MIN_OPEN_SKY_SHARE keep), the mean signed dE/E, the same for the
    direct light alone (what bounces add), the points compared, the seconds
    of the bounce stage and of Radiance, and the arrays (lux) under "arrays"."""
    from skypoint.light.bounce import Interreflection
    from skypoint.light.illuminance import IlluminanceEngine
    from skypoint.light.raycast import offset_origins
    from skypoint.sky import split_sky
    from skypoint.testing.radiance import rtrace_bounces, write_grey_mesh

    p = np.asarray(points, np.float64)
    n = np.asarray(normals, np.float64)
    engine = IlluminanceEngine(scene, split_sky(sky, elements=2000), sky.sun, samples=16)
    try:
        d = engine.evaluate(p, n)
    finally:
        engine.close()
    direct = d.sky_lux + d.sun_lux
    t0 = time.perf_counter()
    indirect = np.zeros(len(p))
    if bounces:
        bounce = Interreflection(scene, sky, bounces, **bounce_options)
        try:
            indirect = bounce.indirect(p, n, triangles)
        finally:
            bounce.close()
    t1 = time.perf_counter()
    if radiance is None:
        mesh = write_grey_mesh(scene.vertices, scene.triangles, scene.albedo, Path(workdir) / "grey.rad")
        # rays from the points skypoint's rays start from (the normal offset)
        origins = offset_origins(p, n.astype(np.float32)).astype(np.float64)
        radiance = rtrace_bounces(sky, origins, n, [mesh], bounces, divisions, workdir=workdir)
    rad = np.asarray(radiance, np.float64)
    t2 = time.perf_counter()
    ok = (rad > MIN_LUX) & (direct > MIN_OPEN_SKY_SHARE * sky.horizontal_illuminance)
    rel = (direct + indirect - rad)[ok] / rad[ok]
    rel0 = (direct - rad)[ok] / rad[ok]
    return {"points": int(ok.sum()), "bounces": int(bounces),
            "median": float(np.median(np.abs(rel))), "p95": float(np.percentile(np.abs(rel), 95)),
            "mean": float(np.mean(rel)),
            "direct_median": float(np.median(np.abs(rel0))), "direct_p95": float(np.percentile(np.abs(rel0), 95)),
            "bounce_s": t1 - t0, "radiance_s": t2 - t1,
            "arrays": {"direct": direct, "indirect": indirect, "radiance": rad}}
