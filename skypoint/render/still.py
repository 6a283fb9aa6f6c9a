"""Direct still renders with skylight (paper §3) — the reference image.

The mesh is seen through an ID buffer (paper §4.1), each pixel's view ray
meets its triangle exactly, and the light there comes from the illuminance
engine: every sky element through its shadow map or ray cast, plus the sun,
with the paper's view regions (§3.2) and per-polygon or per-pixel LOD (§3.3).
On the raycast backend the rays are cast by skypoint/light/still_pooled.py's
compiled loop; `pool` K > 1 pools the LOD residual's shadowing over K x K
pixels of one plane. Pixels without geometry show the sky.
See docs/lod.md#stills.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.geometry.intersect import PixelHits, pixel_hits
from skypoint.errors import InputError
from skypoint.light.result import LodInputs
from skypoint.scene import Scene
from skypoint.sky.types import SkyElements

#: Shadow-map regions for a still, near to far from the eye.
STILL_REGIONS = defaults.STILL.regions
#: LOD granularities: "polygon" decides j per polygon (the paper's §3.3:
#: M_p = area x cos, d_p to its centre); "pixel" treats every pixel's surface
#: sample as a database point (M_p = its footprint x cos, so alpha M_p / d_p^2 = 1).
LOD_GRANULARITIES = ("polygon", "pixel")
#: A still casts a few million rays, so the BVH is built at Embree's medium
#: quality: a quicker build for slightly slower rays
#: (skypoint.light.embree.BUILD_QUALITIES).
STILL_BVH_QUALITY = "medium"


@dataclass(frozen=True)
class StillImage:
    """A rendered frame.

    linear: (h, w, 3) float32 cd/m^2 (albedo x light / pi; sky where empty).
    lux: (h, w) float32 sky + sun + indirect illuminance at the surface; NaN where no geometry.
    sky_lux, sun_lux: (h, w) float32 the two parts (NaN where no geometry).
    elements_used: (h, w) int32 sky elements evaluated (0 where no geometry).
    seconds: time per stage.
    sky_rays: sky rays cast (the compiled still path, skypoint/light/still_pooled.py), else None.
    indirect_lux: (h, w) float32 interreflected illuminance (skypoint/light/bounce.py; 0 without
        bounces, NaN where no geometry).
    """

    linear: np.ndarray
    lux: np.ndarray
    sky_lux: np.ndarray
    sun_lux: np.ndarray
    elements_used: np.ndarray
    seconds: dict[str, float]
    sky_rays: int | None = None
    indirect_lux: np.ndarray | None = None


def still_lod(backend: str, samples: int = 1, granularity: str | None = None,
              pool: int | None = None) -> tuple[str, int]:
    """(granularity, pool) of a still's LOD; None takes the default.

    The default is per pixel pooled over defaults.STILL.lod_pool pixels where
    the pool can run (raycast, one sample per element), else the paper's
    per-polygon LOD. A pool asked for keeps per-pixel LOD unless told otherwise."""
    from skypoint.backends import choose_backend

    can_pool = choose_backend(backend) == "raycast" and samples == 1
    if granularity is None:
        granularity = defaults.STILL.lod_granularity if can_pool or (pool or 1) > 1 else "polygon"
    if pool is None:
        pool = defaults.STILL.lod_pool if can_pool and granularity == "pixel" else 1
    return granularity, int(pool)


def describe_lod(lod: bool, granularity: str, pool: int) -> str:
    """The LOD a still used, for its output line."""
    if not lod:
        return "LOD off"
    if granularity == "polygon":
        return "LOD per polygon"
    return f"LOD per pixel, pooled {pool}x{pool}" if pool > 1 else "LOD per pixel"


def check_frame(path: CameraPath, k: int) -> None:
    """Reject a frame index outside the path."""
    if not 0 <= k < path.n_frames:
        raise InputError(f"frame {k} is out of range: the path has frames 0..{path.n_frames - 1}", path.source)


def surface_pixels(scene: Scene, path: CameraPath, k: int, ctx=None) -> PixelHits:
    """ID-buffer render of frame k, then exact ray-triangle hits per pixel
    (the acquisition's own, skypoint.geometry.intersect.pixel_hits)."""
    from skypoint.gl.id_buffer import IdBuffer

    ids_gl = IdBuffer(scene, path, ctx)
    try:
        ids = ids_gl.render_ids(k, cover=False)
    finally:
        ids_gl.release()
    return pixel_hits(scene, path, k, ids)


def polygon_lod(scene: Scene, triangles: np.ndarray, eye: np.ndarray) -> LodInputs:
    """Per-polygon LOD inputs (paper §3.3) for the pixels' triangles: d_p from the
    polygon's centre to the eye, footprint = its area, cos towards the eye."""
    centre = scene.corners[triangles].mean(axis=1)
    to_eye = np.asarray(eye, np.float64) - centre
    d = np.linalg.norm(to_eye, axis=1)
    cos = np.abs(np.einsum("ij,ij->i", scene.face_normals[triangles], to_eye)) / np.maximum(d, 1e-9)
    return LodInputs(d, scene.areas[triangles], cos)


def pixel_lod(surf: PixelHits, omega: float) -> LodInputs:
    """Per-pixel LOD inputs: each pixel's sample is a point whose footprint is the
    pixel's area on the surface, d^2 omega / cos, seen from distance d."""
    cos = np.maximum(surf.cos, 1e-3)
    return LodInputs(surf.distance, surf.distance**2 * omega / cos, cos)


def sky_background(sky, path: CameraPath, k: int, covered: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) float32 linear sky luminance x colour along each pixel's ray;
    covered (h, w) bool: pixels left 0 (geometry is drawn there)."""
    w, h = path.resolution
    out = np.zeros((h, w, 3), np.float32)
    rows, cols = np.nonzero(np.ones((h, w), bool) if covered is None else ~covered)
    d = path.pixel_directions(k, rows, cols)
    out[rows, cols] = sky.luminance(d)[:, None] * sky.colour(d)
    return out


def render_frame(scene: Scene, sky, path: CameraPath, k: int, *, lod: bool = True,
                 elements: SkyElements | int | None = None, mu: float | None = None, backend: str = "auto",
                 n_regions: int = STILL_REGIONS, samples: int = 1, granularity: str = "polygon",
                 pool: int = 1, fused: bool | None = None, ctx=None,
                 bounces: int = defaults.BOUNCE.bounces) -> StillImage:
    """Render frame k of `path`: the paper's still image, lit by `sky` (a skypoint.sky.Sky).
    granularity: "polygon" (the paper's per-polygon LOD) or "pixel" (see LOD_GRANULARITIES).
    pool: K (odd) > 1 pools the LOD residual's shadowing over K x K pixels of one
    plane (skypoint/light/still_pooled.py; raycast only); 1: each pixel samples its own
    residual (the engine's estimator).
    fused: light through light.still_pooled's compiled loop (the same rays as the engine's
    raycast backend, built from per-normal tables; without LOD the same image);
    None: on raycast with samples 1, else through IlluminanceEngine.evaluate.
    bounces: interreflection on top of the direct light (skypoint/light/bounce.py; 0: none)."""
    from skypoint.light.bounce import check_bounces

    bounces = check_bounces(bounces)
    if granularity not in LOD_GRANULARITIES:
        raise InputError(f"unknown LOD granularity '{granularity}'; valid: {', '.join(LOD_GRANULARITIES)}")
    from skypoint.backends import IlluminanceEngine, choose_backend
    from skypoint.light.still_pooled import check_pool
    from skypoint.sky import split_sky

    pool = check_pool(pool)
    raycast = choose_backend(backend) == "raycast"
    if lod and pool > 1 and not raycast:
        raise InputError("--lod-pool needs the raycast backend")
    if lod and pool > 1 and samples != 1:
        raise InputError("--lod-pool needs one visibility sample per element (--samples 1)")
    if fused is None:
        fused = raycast and samples == 1
    fused = bool(fused) or (lod and pool > 1)

    check_frame(path, k)
    t0 = time.perf_counter()
    if not isinstance(elements, SkyElements):
        elements = split_sky(sky, elements=elements)
    surf = surface_pixels(scene, path, k, ctx)
    t1 = time.perf_counter()
    w, h = path.resolution
    eye = path.eyes[k]
    omega = path.centre_pixel_solid_angle
    # raycast: the sampled residual (pixels are no database: --lod-pool pools them by pixel)
    engine = IlluminanceEngine(scene, elements, sky.sun, backend, mu=mu, pixel_solid_angle=omega,
                               samples=samples, regions="view", viewer=eye, n_regions=n_regions,
                               bvh_quality=STILL_BVH_QUALITY, residual="sampled" if raycast else "auto")
    if not lod:
        lod_inputs = None
    elif granularity == "pixel":
        lod_inputs = pixel_lod(surf, omega)
    else:
        lod_inputs = polygon_lod(scene, surf.triangle, eye)
    rays = None
    try:
        if fused:
            from skypoint.light.still_pooled import pooled_light

            light, counts = pooled_light(engine.visibility, surf, (h, w), lod_inputs, engine.mu, engine.alpha, pool)
            rays = counts["rays"]
        else:
            light = engine.evaluate(surf.points, surf.normals, lod_inputs)
    finally:
        engine.close()
    indirect = np.zeros(len(surf.points))
    if bounces:
        from skypoint.light.bounce import Interreflection

        bounce = Interreflection(scene, sky, bounces)
        try:
            indirect = bounce.indirect(surf.points, surf.normals, surf.triangle)
        finally:
            bounce.close()
    t2 = time.perf_counter()
    covered = np.zeros((h, w), bool)
    covered[surf.rows, surf.cols] = True
    linear = sky_background(sky, path, k, covered)
    sun_rgb = 0.0 if engine.sun is None else light.sun_lux[:, None] * np.asarray(engine.sun.colour)[None, :]
    linear[surf.rows, surf.cols] = scene.albedo[surf.triangle] * (light.sky_rgb + sun_rgb + indirect[:, None]) / np.pi
    sky_lux, sun_lux = np.full((h, w), np.nan, np.float32), np.full((h, w), np.nan, np.float32)
    used = np.zeros((h, w), np.int32)
    ind = np.full((h, w), np.nan, np.float32)
    ind[surf.rows, surf.cols] = indirect
    sky_lux[surf.rows, surf.cols] = light.sky_lux
    sun_lux[surf.rows, surf.cols] = light.sun_lux
    used[surf.rows, surf.cols] = light.elements_used
    seconds = {"surface": t1 - t0, "light": t2 - t1, "total": time.perf_counter() - t0}
    return StillImage(linear, sky_lux + sun_lux + ind, sky_lux, sun_lux, used, seconds, rays, ind)
