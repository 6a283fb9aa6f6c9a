"""Synthetic point sets and ID-buffer references for the point renderer's
tests and benchmark, made the paper's way (§4.3 point acquisition): render
triangle IDs per frame, turn each newly covered pixel into a point.

Colours are the mesh's albedo x an unshadowed light that depends on the
normal only, so every point of a triangle has its triangle's colour and the
reference image of a frame is the ID buffer mapped to those colours.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.camera.view import View
from skypoint.gl.mesh_ids import GBuffer, MeshIDRenderer
from skypoint.scene import Scene

#: Depth agreement (relative) for a drawn point to cover a mesh pixel: the
#: renderer's own depth tolerance, so averaging and coverage agree.
COVER_REL = defaults.POINTS.depth_tolerance


def triangle_colours(scene: Scene, sky) -> tuple[np.ndarray, np.ndarray]:
    """Per-triangle (T, 3) float32 linear colour cd/m^2 and (T,) float32 lux
    under an unshadowed sky: E_sky = Dv (1 + n_z)/2 (an isotropic-sky view
    factor), E_sun = DNI max(0, n.s); colour = albedo (E_sky sky + E_sun sun)/pi."""
    n = scene.face_normals
    e_sky = sky.horizontal_illuminance * (1.0 + n[:, 2]) / 2.0
    e_sun = np.zeros(len(n))
    sun_rgb = np.ones(3)
    if sky.sun is not None:
        e_sun = sky.sun.direct_normal_illuminance * np.maximum(0.0, n @ np.asarray(sky.sun.direction))
        sun_rgb = np.asarray(sky.sun.colour, np.float64)
    sky_rgb = np.asarray(sky.colour(np.array([[0.0, 0.0, 1.0]]))[0], np.float64)
    light = e_sky[:, None] * sky_rgb + e_sun[:, None] * sun_rgb
    rgb = scene.albedo.astype(np.float64) * light / np.pi
    return rgb.astype(np.float32), (e_sky + e_sun).astype(np.float32)


def pixel_footprint(view: View, world: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(n,) m^2 surface area one pixel covers at world points (n, 3) with unit
    normals (n, 3): distance^2 x pixel solid angle / |cos incidence|."""
    t = np.tan(np.radians(view.fov_y) / 2.0)
    ray = world - view.eye
    dist = np.linalg.norm(ray, axis=1)
    fwd = (view.target - view.eye) / np.linalg.norm(view.target - view.eye)
    cos_axis = np.clip(ray @ fwd / dist, 1e-3, 1.0)
    solid = (2.0 * t / view.resolution[1]) ** 2 * cos_axis**3
    cos_inc = np.maximum(np.abs(np.sum(ray / dist[:, None] * normal, axis=1)), 0.05)
    return (dist**2 * solid / cos_inc).astype(np.float32)


def _pixel_angle(view: View) -> float:
    return 2.0 * np.tan(np.radians(view.fov_y) / 2.0) / view.resolution[1]


def _tan_incidence(view: View, g: GBuffer, normals: np.ndarray) -> np.ndarray:
    """(h, w) tan of the angle between each pixel's ray and its surface normal,
    at most 20: how far depth changes across one pixel, in pixel angles."""
    ray = g.world - view.eye
    ray /= np.maximum(np.linalg.norm(ray, axis=-1, keepdims=True), 1e-9)
    c = np.abs(np.sum(ray * normals[np.maximum(g.triangle, 0)], axis=-1))
    return np.minimum(np.sqrt(np.maximum(1 - c**2, 0)) / np.maximum(c, 1e-3), 20.0)


def acquire_points(ctx, scene: Scene, path: CameraPath, sky, frames=None, dedupe: bool = True,
                   limit: int | None = None) -> dict[str, np.ndarray]:
    """Points (position, normal, rgb, footprint, lux, triangle, frame) at the pixel
    centres' surface points of each frame's newly covered pixels. With dedupe,
    pixels already covered by earlier points (drawn with PointRenderer at the
    mesh's depth; a crack its resolve filled is not covered) add nothing, as
    in the paper; `limit` stops at that many points."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.cloud import make_cloud

    frames = range(path.n_frames) if frames is None else frames
    tri_rgb, tri_lux = triangle_colours(scene, sky)
    normals = scene.face_normals
    ids = MeshIDRenderer(ctx, scene, path.resolution)
    blank = np.zeros((4, 8, 3), np.float32)
    parts: list[dict[str, np.ndarray]] = []
    total = 0
    for k in frames:
        view = View.from_path(path, k)
        g = ids.render(view)
        take = g.triangle >= 0
        if dedupe and parts:
            cat = {f: np.concatenate([p[f] for p in parts]) for f in ("position", "rgb", "footprint", "normal", "frame")}
            cloud = make_cloud(cat["position"], cat["rgb"], cat["footprint"], normal=cat["normal"],
                               acquired_from=path.eyes[cat["frame"]])
            r = make_point_renderer(ctx, cloud, path.resolution, blank)
            r.lod = None  # coverage of every point, as the database's acquisition tests it
            drawn = r.render(view, 1.0)
            # covered: a point drawn at the mesh's depth there (one behind a wall covers
            # nothing); a crack the resolve filled from its neighbours (coverage 0.5) is
            # a hole between the points, as in the database's acquisition (testing/coverage.py)
            tol = g.depth * (COVER_REL + _pixel_angle(view) * _tan_incidence(view, g, normals))
            take &= ~((drawn.coverage == 1.0) & (np.abs(drawn.depth - g.depth) <= tol))
            r.release()
        tri = g.triangle[take]
        world = g.world[take].astype(np.float64)
        part = {"position": world.astype(np.float32), "rgb": tri_rgb[tri], "lux": tri_lux[tri], "triangle": tri,
                "normal": normals[tri].astype(np.float32),
                "footprint": pixel_footprint(view, world, normals[tri]),
                "frame": np.full(len(tri), k, np.int32)}
        parts.append(part)
        total += len(tri)
        if limit is not None and total >= limit:
            break
    ids.release()
    out = {f: np.concatenate([p[f] for p in parts]) for f in parts[0]}
    if limit is not None:
        out = {f: v[:limit] for f, v in out.items()}
    return out
