"""Point acquisition (paper §4.1): exact ID-buffer bytes, exact ray-triangle
points, coverage of every townscape frame, and the GPU/numpy coverage twins."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.db.codec import decode_octahedral
from skypoint.testing.coverage import covered_pixels
from skypoint.geometry.intersect import intersect_rays
from skypoint.scene import make_scene

from tolerances import F64_ABS

pytestmark = pytest.mark.gl


def _tiny():
    """A 4x4 view of the plane y = 0 from (0, -5, 0) with a 90 deg field of view:
    pixel centres hit x, z in {-3.75, -1.25, 1.25, 3.75}. Triangle 0 fills the
    lower left, triangle 1 the right half, triangle 2 (y = -1, nearer) hides the
    top-right pixel's ray (it meets y = -1 at x = z = 3). Every pixel centre is
    >= 0.5 m from every edge, so no rasterisation tie-break is involved."""
    v = [(-5, 0, -5), (0, 0, -5), (-5, 0, 5),
         (0, 0, -20), (20, 0, -20), (0, 0, 20),
         (2, -1, 1.5), (5, -1, 1.5), (3.5, -1, 5)]
    scene = make_scene(np.array(v, float), np.arange(9).reshape(3, 3))
    path = make_path([(0, -5, 0)], [(0, 0, 0)], resolution=(4, 4), fov_y=90.0, near=0.1, far=100.0)
    return scene, path


def test_id_buffer_exact_bytes(gl_ctx):
    from skypoint.preprocess.acquire import Acquirer

    scene, path = _tiny()
    acq = Acquirer(scene, path, gl_ctx)
    ids = acq.render_ids(0, cover=False)
    acq.release()
    expected = np.array([[0, 0, 2, 3],
                         [1, 0, 2, 2],
                         [1, 0, 2, 2],
                         [1, 1, 2, 2]], "<u4")
    assert ids.tobytes() == expected.tobytes()


def test_intersections_lie_on_their_triangles(small_boxes, gl_ctx):
    from skypoint.preprocess.acquire import Acquirer

    scene = small_boxes.scene
    path = dataclasses.replace(small_boxes.path, resolution=(96, 96))
    acq = Acquirer(scene, path, gl_ctx)
    ids = acq.render_ids(0, cover=False)
    acq.release()
    rows, cols = np.nonzero(ids)
    tri = ids[rows, cols].astype(np.int64) - 1
    corners = scene.vertices[scene.triangles[tri]]
    hits = intersect_rays(path.eyes[0], path.pixel_directions(0, rows, cols), corners)
    assert hits.valid.mean() > 0.999
    u, v = hits.u[hits.valid], hits.v[hits.valid]
    assert np.all(u >= 0) and np.all(v >= 0) and np.all(u + v <= 1 + 1e-12)
    c = corners[hits.valid]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    plane = np.abs(np.einsum("ij,ij->i", hits.points[hits.valid] - c[:, 0], n))
    # float64 on coordinates of ~100 m: rounding is ~1e-14 m; 1e-9 leaves room
    assert plane.max() < 1e-9
    # the point is on the pixel's ray unless its barycentrics were clamped
    # (a centre a hair outside the edge): the ray misses by under a pixel
    d = path.pixel_directions(0, rows, cols)[hits.valid]
    off = hits.points[hits.valid] - path.eyes[0]
    miss = np.linalg.norm(off - np.einsum("ij,ij->i", off, d)[:, None] * d, axis=1)
    pixel = 2 * np.tan(np.radians(path.fov_y) / 2) / 96 * np.linalg.norm(off, axis=1)
    assert np.all(miss <= pixel)


def test_second_pass_adds_nothing(small_boxes, gl_ctx):
    from skypoint.preprocess.acquire import Acquirer

    path = dataclasses.replace(small_boxes.path, resolution=(128, 128))
    acq = Acquirer(small_boxes.scene, path, gl_ctx)
    first = acq.acquire(5)
    assert len(first["position"]) > 1000
    acq.add_points(first["position"], first["normal_oct"], first["footprint"], 5)
    again = acq.acquire(5)
    acq.release()
    assert len(again["position"]) == 0


def test_camera_inside_geometry(gl_ctx):
    """Inside a closed box the camera sees its inner walls: points face the eye."""
    from skypoint.preprocess.acquire import Acquirer
    from skypoint.samples.geometry import boxes

    v, t = boxes(np.array([[-1.0, -1.0, -1.0]]), np.array([[1.0, 1.0, 1.0]]))
    scene = make_scene(v, t)
    path = make_path([(0, 0, 0), (0.1, 0, 0)], [(0, 1, 0), (1, 1, 0)], resolution=(32, 32), near=0.05, far=10.0)
    acq = Acquirer(scene, path, gl_ctx)
    cols = acq.acquire(0)
    acq.release()
    normals = decode_octahedral(cols["normal_oct"])
    to_eye = path.eyes[0] - cols["position"]
    assert len(normals) == 32 * 32
    assert np.all(np.einsum("ij,ij->i", normals, to_eye) > 0)


def _mesh_depth(scene, path, k, rc=None):
    """Eye depth (m) of the mesh per pixel by open3d ray casting, inf = none:
    an oracle independent of the GL rasteriser. Rays start on the near plane,
    as the rasteriser clips what is nearer (the path grazes a wall)."""
    import open3d as o3d

    if rc is None:
        rc = o3d.t.geometry.RaycastingScene()
        rc.add_triangles(scene.vertices.astype(np.float32), scene.triangles.astype(np.uint32))
    d = path.pixel_directions(k)
    cos = d @ path.basis(k)[2]
    start = path.near / cos
    w, h = path.resolution
    rays = np.concatenate([path.eyes[k] + d * start[..., None], d], axis=-1).reshape(-1, 6).astype(np.float32)
    t = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().reshape(h, w).astype(np.float64) + start
    depth = t * cos
    depth[depth > path.far] = np.inf
    return depth


@pytest.mark.parametrize("max_splat_px", [None, 2])
def test_every_townscape_frame_is_covered(townscape, tmp_path, max_splat_px):
    """After preprocessing, the stored points splatted by their footprint (the
    acquisition's own rule, in numpy) cover >= 99.5 % of the mesh's pixels in
    every frame; by construction every uncovered pixel got a point, so only
    pixels where GL and the ray caster disagree on the visible surface (edge
    pixels) may miss. The same with splats cut at 2 px (--max-splat-px 2),
    which takes more points."""
    from skypoint.db import open_database
    from skypoint.preprocess import preprocess

    path = dataclasses.replace(townscape.path, resolution=(100, 60))
    preprocess(townscape.scene, path, tmp_path / "t.db", max_splat_px=max_splat_px)
    with open_database(tmp_path / "t.db") as db:
        pts = db.read(["position", "normal", "footprint", "frame"])
        assert db.max_splat_px == (8 if max_splat_px is None else max_splat_px)
        elongation = db.surfel_max_elongation
    import open3d as o3d

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(townscape.scene.vertices.astype(np.float32), townscape.scene.triangles.astype(np.uint32))
    worst = 1.0
    for k in range(path.n_frames):
        depth = _mesh_depth(townscape.scene, path, k, rc)
        mesh = np.isfinite(depth)
        cov = covered_pixels(path, k, depth, pts["position"], pts["normal"], pts["footprint"], pts["frame"],
                             max_splat_px, elongation)
        worst = min(worst, (cov & mesh).sum() / mesh.sum())
    assert worst >= 0.995


@pytest.mark.parametrize("max_splat_px, elongation", [(None, None), (2, None), (None, 100.0)])
def test_gpu_and_numpy_coverage_agree(townscape, gl_ctx, max_splat_px, elongation):
    """The shader and its numpy twin mark the same pixels (float32 vs float64
    differ only where a ray grazes a surfel's rim: under 0.5 % of pixels),
    with splats of the default reach and cut at 2 px, and with surfels capped
    at the default elongation and uncapped (databases made before the cap)."""
    from skypoint.preprocess.acquire import Acquirer

    path = dataclasses.replace(townscape.path, resolution=(120, 72))
    acq = Acquirer(townscape.scene, path, gl_ctx, max_splat_px, elongation)
    cols = acq.acquire(10)
    acq.add_points(cols["position"], cols["normal_oct"], cols["footprint"], 10)
    k = 16
    ids_all = acq.render_ids(k, cover=False)
    ids = acq.render_ids(k)
    gl_cov = (ids_all > 0) & (ids == 0)
    z_ndc = 2.0 * acq.depth().astype(np.float64) - 1.0
    acq.release()
    n, f = path.near, path.far
    depth = np.where(ids_all > 0, 2 * n * f / (f + n - z_ndc * (f - n)), np.inf)
    np_cov = covered_pixels(path, k, depth, cols["position"], decode_octahedral(cols["normal_oct"]),
                            cols["footprint"], np.full(len(cols["position"]), 10), max_splat_px, elongation)
    assert gl_cov.sum() > 1000
    assert (gl_cov != np_cov).mean() < 0.005


def test_point_pages_and_blocks_do_not_change_coverage(small_boxes, gl_ctx, monkeypatch):
    """Stored points split over many SSBO pages (777 points each, so blocks
    straddle page ends) cover exactly the pixels one page covers."""
    import skypoint.gl.id_buffer as id_buffer
    import skypoint.preprocess.acquire as acquire

    path = dataclasses.replace(small_boxes.path, resolution=(128, 128))

    def covered(page_points):
        monkeypatch.setattr(id_buffer, "_PAGE_POINTS", page_points)
        acq = acquire.Acquirer(small_boxes.scene, path, gl_ctx)
        for k in (2, 5):
            cols = acq.acquire(k)
            acq.add_points(cols["position"], cols["normal_oct"], cols["footprint"], k)
        ids = acq.render_ids(8)
        pages = len(acq._pages)
        acq.release()
        return ids, pages

    one, n_one = covered(1 << 22)
    many, n_many = covered(777)
    assert n_one == 1 and n_many > 3
    assert one.tobytes() == many.tobytes()


def test_surfel_elongation_is_capped(rng):
    """A surfel is the ellipse through its acquisition pixel's corners: semi-
    axes sqrt(1/2) a / cos and sqrt(1/2) a, a = sqrt(footprint cos), on the
    tangent plane. Its long one stays within defaults.ACQUIRE.surfel_max_elongation times the
    short one; surfels seen nearer face-on than that are unchanged."""
    from skypoint import defaults
    from skypoint.testing.coverage import surfel_axes

    n = 2000
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    pos = rng.uniform(-5, 5, (n, 3))
    eye = pos + rng.normal(size=(n, 3)) * 10
    fp = rng.uniform(1e-4, 1e-2, n)
    ray = (pos - eye) / np.linalg.norm(pos - eye, axis=1, keepdims=True)
    cos = np.maximum(np.abs(np.einsum("ij,ij->i", ray, normal)), defaults.ACQUIRE.footprint_min_cos)
    a = np.sqrt(fp * cos)
    for k in (defaults.ACQUIRE.surfel_max_elongation, 4.0, defaults.DATABASE.legacy_elongation):
        u, v, ru, rv = surfel_axes(pos, normal, fp, eye, k)
        np.testing.assert_allclose(rv, np.sqrt(0.5) * a)
        np.testing.assert_allclose(ru, np.sqrt(0.5) * a * np.minimum(1 / cos, k))
        assert (ru <= k * rv * (1 + 1e-12)).all()
        np.testing.assert_allclose(np.einsum("ij,ij->i", u, normal), 0.0, atol=F64_ABS)   # on the tangent plane
        np.testing.assert_allclose(np.einsum("ij,ij->i", v, normal), 0.0, atol=F64_ABS)
    assert (1 / cos > defaults.ACQUIRE.surfel_max_elongation).mean() > 0.2    # the cap was exercised
    # the legacy value leaves every surfel as it was
    _, _, ru, rv = surfel_axes(pos, normal, fp, eye, defaults.DATABASE.legacy_elongation)
    np.testing.assert_allclose(ru / rv, 1 / cos)
