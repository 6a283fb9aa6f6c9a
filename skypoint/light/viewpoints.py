"""Surface points seen from a camera path, with their LOD inputs: test and
benchmark material (the point database makes its own with the paper's ID
buffer; this casts a strided subset of the path's pixel rays with Embree)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.camera.path import CameraPath
from skypoint.light.result import LodInputs
from skypoint.scene import Scene


@dataclass(frozen=True)
class ViewPoints:
    """points (N, 3) m, normals (N, 3) unit facing the camera, triangle (N,) int64, lod."""

    points: np.ndarray
    normals: np.ndarray
    triangle: np.ndarray
    lod: LodInputs


def points_from_path(scene: Scene, path: CameraPath, stride: int = 4, frames: int | None = None) -> ViewPoints:
    """Hit points of every `stride`-th pixel (rows and columns) of each frame.

    LOD inputs: distance = nearest distance to the path's eyes, footprint = the
    footprint of one pixel, d^2 * Omega_pixel / |cos|, at the frame that saw it (what
    the database stores for a point acquired there; the stride only thins the set),
    cos_view = |cos| at the nearest eye.
    """
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(o3d.core.Tensor(scene.vertices.astype(np.float32)),
                     o3d.core.Tensor(scene.triangles.astype(np.uint32)))
    w, h = path.resolution
    rows, cols = np.mgrid[stride // 2:h:stride, stride // 2:w:stride]
    pix = 2 * np.tan(np.radians(path.fov_y) / 2) / h
    normals_all = scene.face_normals
    pts, nrm, tri, foot = [], [], [], []
    for k in range(path.n_frames if frames is None else frames):
        d = path.pixel_directions(k, rows.ravel(), cols.ravel())
        eye = np.broadcast_to(path.eyes[k], d.shape)
        ans = rs.cast_rays(o3d.core.Tensor(np.hstack([eye, d]).astype(np.float32)))
        t = ans["t_hit"].numpy().astype(np.float64)
        ok = np.isfinite(t)
        tid = ans["primitive_ids"].numpy()[ok].astype(np.int64)
        p = eye[ok] + d[ok] * t[ok, None]
        n = normals_all[tid]
        cos = np.einsum("ij,ij->i", n, d[ok])
        n = np.where(cos[:, None] > 0, -n, n)       # face the camera
        pts.append(p), nrm.append(n), tri.append(tid)
        foot.append(t[ok] ** 2 * pix**2 / np.maximum(np.abs(cos), 0.05))
    p, n = np.concatenate(pts), np.concatenate(nrm)
    dist = np.full(len(p), np.inf)
    cosv = np.zeros(len(p))
    for e in path.eyes:
        v = e - p
        dd = np.linalg.norm(v, axis=1)
        better = dd < dist
        dist[better] = dd[better]
        cosv[better] = np.abs(np.einsum("ij,ij->i", v[better], n[better])) / np.maximum(dd[better], 1e-9)
    return ViewPoints(p, n, np.concatenate(tri), LodInputs(dist, np.concatenate(foot), cosv))
