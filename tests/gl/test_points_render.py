"""The point renderer (issue 6) on tiny exact cases, and a whole townscape
frame against its ID-buffer reference."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.camera.view import View
from skypoint.geometry.frustum import visible_chunks
from skypoint.geometry.morton import morton_order
from skypoint.points.cloud import PointCloud, make_cloud
from skypoint.points.sky import sample_sky_map, sky_map
from tolerances import EXPORT_HOLE_FRACTION_TOL, POINT_FRAME_MEAN_ABS_REGRESSION_8BIT

from tolerances import CPU_LOG2_ABS, F32_CHAIN_REL, HALF_FLOAT_REL, RGB9E5_REL, SKY_CUBE_REL


class FlatSky:
    """A uniform sky of luminance L and white colour (duck-types skypoint.sky.Sky)."""

    def __init__(self, lum: float = 100.0):
        self.lum, self.sun, self.horizontal_illuminance = lum, None, np.pi * lum

    def luminance(self, d):
        return np.full(np.asarray(d).reshape(-1, 3).shape[0], self.lum)

    def colour(self, d):
        return np.ones((np.asarray(d).reshape(-1, 3).shape[0], 3))


def _view(res=(8, 8)) -> View:
    # eye at the origin looking along +y; pixel centres at y = 10 are 10*tan steps apart
    return View(np.zeros(3), np.array([0.0, 10.0, 0.0]), 60.0, 0.1, 100.0, res)


def _pixel_point(view: View, row: int, col: int, dist: float) -> np.ndarray:
    """World point at view depth `dist` through the centre of pixel (row, col)."""
    w, h = view.resolution
    b = view.ray_basis()
    x, y = (col + 0.5) / w * 2 - 1, 1 - (row + 0.5) / h * 2
    return dist * (x * b[0] + y * b[1] + b[2])


def _acquired_cloud(pts: dict, path) -> PointCloud:
    """The cloud of points_synthetic.acquire_points' points along `path`
    (each surfel shaped by the eye of the frame that acquired it)."""
    return make_cloud(pts["position"], pts["rgb"], pts["footprint"], pts["lux"], pts["normal"], path.eyes[pts["frame"]])


def _render(gl_ctx, pts, rgb, fp, normal=None, res=(8, 8), exposure=1e-2, method="compute", max_splat_px=None):
    from skypoint.gl.point_renderers import make_point_renderer

    view = _view(res)
    cloud = make_cloud(pts, rgb, fp, normal=normal, acquired_from=None if normal is None else
                       np.broadcast_to(view.eye, np.asarray(pts).shape), max_splat_px=max_splat_px)
    r = make_point_renderer(gl_ctx, cloud, res, sky_map(FlatSky(), 64), method)
    frame = r.render(view, exposure)
    r.release()
    return frame


def test_morton_order_is_a_permutation_and_chunks_bound_their_points(rng):
    p = rng.uniform(-50, 50, (10_000, 3))
    order = morton_order(p, quantise="divide")
    assert np.array_equal(np.sort(order), np.arange(len(p)))
    cloud = make_cloud(p, np.ones_like(p), np.ones(len(p)), chunk=1000)
    assert cloud.n_chunks == 10
    for c in range(cloud.n_chunks):
        s = slice(cloud.chunk_start[c], cloud.chunk_start[c + 1])
        assert np.all(cloud.position[s] >= cloud.chunk_bounds[c, 0]) and np.all(cloud.position[s] <= cloud.chunk_bounds[c, 1])
    # Morton order keeps neighbours together: a tenth of the points spans about
    # an octant to a quarter of the cube, where a random tenth spans ~98 % of it
    volume = np.prod(cloud.chunk_bounds[:, 1] - cloud.chunk_bounds[:, 0], axis=1)
    assert np.median(volume) < 0.3 * 100.0**3


def test_lod_order_sorts_each_run_by_level_and_morton_order_interleaves_the_axes_bits(rng):
    """The orders as their definitions say, against the whole-array forms
    they replaced (which took ~100 bytes a point): lod_order sorts by (run,
    level, index in the run); morton_order by the 30-bit interleaved code."""
    from skypoint.points.cloud import lod_order

    for n, chunk in ((0, 8), (5, 8), (64, 8), (1000, 64), (4099, 1024), (7, 1)):
        i = np.arange(n)
        local, bits = i % chunk, max(int(chunk - 1).bit_length(), 1)
        trailing = np.array([(int(x) & -int(x)).bit_length() - 1 if x else bits for x in local], np.int64)
        level = np.where(local == 0, 0, bits - trailing)
        assert np.array_equal(lod_order(n, chunk), np.lexsort((local, level, i // chunk))), (n, chunk)
    p = rng.uniform(-50, 50, (5000, 3)).astype(np.float32)
    p64 = p.astype(np.float64)
    q = ((p64 - p64.min(axis=0)) / (p64.max(axis=0) - p64.min(axis=0)) * 1023).astype(np.uint64)
    code = sum(((q[:, a] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + a) for b in range(10) for a in range(3))
    assert np.array_equal(morton_order(p, quantise="divide"), np.argsort(code, kind="stable"))
    with pytest.raises(ValueError, match="chunk must be 1..65535 points, got 65536"):
        make_cloud(p, np.ones_like(p), np.ones(len(p)), chunk=1 << 16)  # the renderer packs counts in 16 bits


def test_frustum_culling_keeps_chunks_ahead_and_drops_those_behind():
    bounds = np.array([[[-1, 9, -1], [1, 11, 1]], [[-1, -11, -1], [1, -9, 1]], [[50, 9, -1], [52, 11, 1]]], np.float32)
    assert visible_chunks(bounds, _view().view_projection()).tolist() == [0]


def test_frame_blocks_cover_each_chunk_s_drawn_prefix_in_blocks_of_64():
    """The single pass's work list: every drawn point of every chunk in
    exactly one block, in order, a block <= BLOCK_POINTS points of one
    chunk, each word carrying its chunk's surfel growth; empty blocks pad
    it to whole workgroups."""
    from skypoint.gl.point_renderers import base
    from skypoint.points import pack

    count = np.array([1000, 64, 1, 200, 5000])
    drawn = np.array([130, 64, 0, 200, 65])
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    blocks = pack.frame_blocks(first, count, drawn, base.group_slots())
    per_group = base.group_slots() // pack.BLOCK_POINTS
    assert len(blocks) % per_group == 0
    n = blocks[:, 1] & 0xFFFF
    used = blocks[n > 0]
    assert np.all(n <= pack.BLOCK_POINTS) and not np.any(blocks[n == 0])
    covered = np.concatenate([np.arange(b[0], b[0] + (b[1] & 0xFFFF)) for b in used])
    want = np.concatenate([np.arange(f, f + d) for f, d in zip(first, drawn)])
    assert np.array_equal(covered, want)  # each drawn point once, in order
    chunk = np.searchsorted(first, used[:, 0], side="right") - 1
    assert np.all(used[:, 0] + (used[:, 1] & 0xFFFF) <= first[chunk] + drawn[chunk])  # within its chunk
    grow = (used[:, 1] >> 16).astype(np.uint16).view(np.float16).astype(float)
    assert np.allclose(grow, np.sqrt(count[chunk] / drawn[chunk]), rtol=HALF_FLOAT_REL)  # half-float growth
    assert len(pack.frame_blocks(first, count, np.zeros(5, np.int64), base.group_slots())) == 0


def test_sky_map_lookup_matches_the_sky_model():
    from skypoint.sky.model import make_sky, make_sun

    sky = make_sky(12, horizontal_illuminance=16000, sun=make_sun(32, 225, 70000))
    table = sky_map(sky)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.05  # above the horizon (the map's edge there is one texel soft)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    exact = sky.luminance(d)[:, None] * sky.colour(d)
    rel = np.abs(sample_sky_map(table, d) - exact) / exact
    # bilinear on a 0.35-degree grid: well under the 1/255 an 8-bit frame resolves
    assert np.median(rel) < 1e-3 and rel.max() < 0.02


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu", "points"])
def test_the_sky_behind_the_points_is_the_sky_model_towards_each_pixel(gl_ctx, method):
    """The sky (a cube map resampled from the lat-long map) and the sRGB
    encoding (square roots, no pow) match the model through tonemap.to_8bit,
    across cube faces and their seams."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.tonemap import exposure_for_sky, to_8bit
    from skypoint.sky.model import make_sky, make_sun

    sky = make_sky(12, horizontal_illuminance=16000, sun=make_sun(32, 225, 70000))
    k = exposure_for_sky(sky, stops=2.0)  # brighter: fewer pixels clip to white
    cloud = make_cloud([[0.0, 0.0, -500.0]], [[1.0, 1.0, 1.0]], [1e-4])  # out of every view
    r = make_point_renderer(gl_ctx, cloud, (64, 48), sky_map(sky), method)
    for target in ([10.0, 0.0, 3.0], [-3.0, -7.0, 8.0], [0.01, 0.0, 10.0], [7.0, 7.0, 0.5]):
        view = View(np.zeros(3), np.array(target), 90.0, 0.1, 100.0, (64, 48))
        w, h = view.resolution
        x, y = np.meshgrid((np.arange(w) + 0.5) / w * 2 - 1, 1 - (np.arange(h) + 0.5) / h * 2)
        b = view.ray_basis()
        d = x[..., None] * b[0] + y[..., None] * b[1] + b[2]
        d = (d / np.linalg.norm(d, axis=-1, keepdims=True)).reshape(-1, 3)
        ref = to_8bit((sky.luminance(d)[:, None] * sky.colour(d)).reshape(h, w, 3), k).astype(float)
        diff = np.abs(r.render_srgb(view, k).astype(float) - ref)
        assert diff.mean() < 0.05 and diff.max() <= 1.0, (target, diff.mean(), diff.max())
    r.release()


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu", "points"])
def test_one_point_lights_its_pixel_and_the_rest_is_sky(gl_ctx, method):
    view = _view()
    p = _pixel_point(view, 3, 5, 10.0)
    f = _render(gl_ctx, [p], [[40.0, 20.0, 10.0]], [1e-4], method=method)
    assert f.coverage[3, 5] == 1.0
    np.testing.assert_allclose(f.linear[3, 5], [40.0, 20.0, 10.0], rtol=RGB9E5_REL)
    others = np.ones((8, 8), bool)
    others[3, 5] = False
    assert np.all(f.coverage[others] == 0.0)
    np.testing.assert_allclose(f.linear[others], 100.0, rtol=SKY_CUBE_REL)  # the uniform sky map
    assert f.depth[3, 5] == pytest.approx(10.0, rel=F32_CHAIN_REL)


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu"])
def test_nearest_surface_wins_and_on_it_the_point_centred_nearest_the_pixel(gl_ctx, method):
    view = _view()
    w, h = view.resolution
    centred = _pixel_point(view, 4, 4, 10.0)
    off = 10.0 * (0.3 / w * 2) * view.ray_basis()[0]  # 0.3 px to the right at 10 m: same pixel
    behind = _pixel_point(view, 4, 4, 11.0)            # 10 % behind, centred
    f = _render(gl_ctx, [centred, centred + off, behind], [[10, 10, 10], [30, 30, 30], [1000, 1000, 1000]], [1e-4] * 3, method=method)
    # same depth bucket: the point nearer the pixel centre; the one behind is hidden
    np.testing.assert_allclose(f.linear[4, 4], 10.0, rtol=RGB9E5_REL)
    f = _render(gl_ctx, [centred + off, behind], [[30, 30, 30], [1000, 1000, 1000]], [1e-4] * 2, method=method)
    np.testing.assert_allclose(f.linear[4, 4], 30.0, rtol=RGB9E5_REL)  # nearer wins though off-centre
    assert f.depth[4, 4] == pytest.approx(10.0, rel=F32_CHAIN_REL)


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu"])
def test_surfel_splat_grows_with_footprint_and_faces_by_normal(gl_ctx, method):
    view = _view((16, 16))
    p = _pixel_point(view, 8, 8, 10.0)
    pix = 2 * np.tan(np.radians(30)) / 16 * 10.0  # pixel size (m) at 10 m
    facing = np.array([[0.0, -1.0, 0.0]])
    small = _render(gl_ctx, [p], [[50, 50, 50]], [pix**2 * 0.5], facing, (16, 16), method=method)
    big = _render(gl_ctx, [p], [[50, 50, 50]], [(5 * pix) ** 2], facing, (16, 16), method=method)
    assert (small.coverage == 1).sum() == 1
    # a facing square pixel patch of 5x5 px: its surfel is the ellipse through
    # the corners, a disc of radius 5/sqrt(2) = 3.5 px: pi r^2 = 39 px
    assert 30 <= (big.coverage == 1).sum() <= 50
    edge_on = _render(gl_ctx, [p], [[50, 50, 50]], [(5 * pix) ** 2], np.array([[1.0, 0.0, 0.0]]), (16, 16), method=method)
    assert (edge_on.coverage == 1).sum() <= 1  # seen edge-on, a surfel is (almost) nothing


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu"])
def test_a_cloud_draws_no_splat_beyond_its_max_splat_px(gl_ctx, method):
    """A database made with --max-splat-px N (PointCloud.max_splat_px) draws
    every splat within N px of its centre: a surfel 7 px across is cut to the
    5 x 5 box of reach 2, wherever the renderer's own defaults.POINTS.max_splat_px is."""
    view = _view((16, 16))
    p = _pixel_point(view, 8, 8, 10.0)
    pix = 2 * np.tan(np.radians(30)) / 16 * 10.0
    facing = np.array([[0.0, -1.0, 0.0]])
    full = _render(gl_ctx, [p], [[50, 50, 50]], [(5 * pix) ** 2], facing, (16, 16), method=method)
    cut = _render(gl_ctx, [p], [[50, 50, 50]], [(5 * pix) ** 2], facing, (16, 16), max_splat_px=2, method=method)
    rows, cols = np.nonzero(cut.coverage == 1)
    assert 16 <= len(rows) <= 25 < (full.coverage == 1).sum()
    assert rows.max() - rows.min() <= 4 and cols.max() - cols.min() <= 4


@pytest.mark.gl
def test_the_renderer_s_reach_can_be_raised_past_its_cloud_s(gl_ctx):
    """play's free flight draws a --max-splat-px 2 cloud with defaults.POINTS.max_splat_px
    (renderer.max_splat_px): the same surfel whole again."""
    from skypoint import defaults
    from skypoint.gl.point_renderers import make_point_renderer

    view = _view((16, 16))
    p = _pixel_point(view, 8, 8, 10.0)
    pix = 2 * np.tan(np.radians(30)) / 16 * 10.0
    cloud = make_cloud([p], [[50, 50, 50]], [(5 * pix) ** 2], normal=np.array([[0.0, -1.0, 0.0]]),
                       acquired_from=view.eye[None, :], max_splat_px=2)
    r = make_point_renderer(gl_ctx, cloud, (16, 16), sky_map(FlatSky(), 64))
    cut = (r.render(view, 1e-2).coverage == 1).sum()
    r.max_splat_px = defaults.POINTS.max_splat_px
    whole = (r.render(view, 1e-2).coverage == 1).sum()
    r.release()
    assert cut <= 25 and 30 <= whole <= 50


@pytest.mark.gl
@pytest.mark.parametrize("method", ["compute", "cpu"])
def test_a_one_pixel_crack_is_filled_but_a_silhouette_does_not_grow(gl_ctx, method):
    view = _view((12, 12))
    ring = [(r, c) for r in range(3, 6) for c in range(3, 6) if (r, c) != (4, 4)]
    edge = [(r, 9) for r in range(0, 12)]  # a one-column line: neighbours beside it see 3 covered
    pts = [_pixel_point(view, r, c, 10.0) for r, c in ring + edge]
    rgb = [[10.0 * (i + 1)] * 3 for i in range(len(ring))] + [[5.0] * 3] * len(edge)
    f = _render(gl_ctx, pts, rgb, [1e-4] * len(pts), res=(12, 12), method=method)
    assert f.coverage[4, 4] == 0.5
    np.testing.assert_allclose(f.linear[4, 4], np.mean(rgb[:len(ring)], axis=0), rtol=RGB9E5_REL)
    assert np.all(f.coverage[:, 8] == 0) and np.all(f.coverage[:, 10] == 0)


@pytest.mark.gl
def test_a_gap_two_pixels_deep_closes_in_the_second_fill(gl_ctx):
    """A 2 x 3 px gap in a wall of one point per pixel: its corners see 5
    covered neighbours and fill first; its middles see 3 until then, 5
    after. A 2 x 5 gap's middle pixels see 4 even then and stay empty (sky):
    the fill closes cracks, it does not paint over holes."""
    from skypoint.gl.point_renderers import make_point_renderer

    view = _view((16, 16))
    gap = {(r, c) for r in (4, 5) for c in (3, 4, 5)} | {(r, c) for r in (10, 11) for c in range(4, 9)}
    cells = [(r, c) for r in range(16) for c in range(16) if (r, c) not in gap]
    pts = [_pixel_point(view, r, c, 10.0) for r, c in cells]
    cloud = make_cloud(pts, [[40.0] * 3] * len(pts), [1e-4] * len(pts))
    r = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64))
    r.lod = None  # each point its one pixel
    f = r.render(view, 1e-2)
    r.release()
    assert np.all(f.coverage[4:6, 3:6] == 0.5)
    np.testing.assert_allclose(f.linear[4:6, 3:6], 40.0, rtol=RGB9E5_REL)
    assert np.all(f.coverage[10:12, 4:9][:, [0, 4]] == 0.5)         # the long gap's ends fill
    assert np.all(f.coverage[10:12, 6] == 0.0)                       # its middle stays open


@pytest.mark.gl
def test_point_lod_draws_a_far_dense_wall_with_fewer_points_and_the_same_image(gl_ctx):
    """A wall 40 m away sampled at ~36 points per pixel: with LOD about
    LOD_POINTS_PER_PIXEL per pixel are drawn, the image keeps its coverage
    and (a smooth colour ramp) its colours."""
    from skypoint.gl.point_renderers import base, make_point_renderer

    view = View(np.zeros(3), np.array([0.0, 40.0, 0.0]), 60.0, 0.1, 100.0, (64, 64))
    g = np.arange(-10.0, 10.0, 0.12)
    x, z = np.meshgrid(g, g)
    pts = np.stack([x.ravel(), np.full(x.size, 40.0), z.ravel()], axis=1)
    rgb = np.repeat((50.0 + 2.0 * pts[:, :1]), 3, axis=1)
    cloud = make_cloud(pts, rgb, np.full(len(pts), 0.12**2), normal=np.tile([0.0, -1.0, 0.0], (len(pts), 1)))
    r = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64))
    r.lod = None
    full = r.render(view, 1e-2)
    all_drawn = r.points_drawn
    r.lod = base.LOD_POINTS_PER_PIXEL
    lod = r.render(view, 1e-2)
    r.release()
    assert r.points_drawn < 0.25 * all_drawn
    assert ((full.coverage > 0) != (lod.coverage > 0)).mean() < 0.005
    both = (full.coverage > 0) & (lod.coverage > 0)
    assert np.abs(full.linear[both] - lod.linear[both]).mean() < 0.3  # the ramp is 1.4 per pixel


def test_chunk_area_counts_ground_seen_twice_at_grazing_angles_once():
    """A 3.1 m square of ground sampled by two frames far off at grazing
    angles: the footprints count it twice, the capped surfels a fraction of
    it; LOD's estimate is the one sheet the chunk's box holds."""
    g = np.arange(32) * 0.1
    x, y = np.meshgrid(g, g)
    grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    pts = np.concatenate([grid, grid + [0.05, 0.05, 0.0]])
    eye = np.broadcast_to([1.5, -50.0, 1.7], pts.shape)
    cloud = make_cloud(pts, np.ones((len(pts), 3)), np.full(len(pts), 0.01),
                       normal=np.tile([0.0, 0.0, 1.0], (len(pts), 1)), acquired_from=eye, chunk=4096)
    area, axis_area = cloud.chunk_area()
    surfels = (2.0 * cloud.radii[:, 0] * cloud.radii[:, 1]).sum()
    assert surfels < 0.5 * 3.15**2 < 2 * 3.15**2 < cloud.footprint.sum()
    assert area[0] == pytest.approx(3.15**2, rel=F32_CHAIN_REL) and axis_area[0, 2] == pytest.approx(3.15**2, rel=F32_CHAIN_REL)
    assert axis_area[0, 0] == axis_area[0, 1] == 0.0     # no wall: nothing seen along x or y


@pytest.mark.gl
def test_point_lod_keeps_ground_seen_at_grazing_angles_closed(gl_ctx):
    """A walk along open ground, points acquired the paper's way on every
    frame; its first frame sees the far ground at grazing angles, where a
    point's capped surfel covers a sliver of its footprint's strip. LOD
    must not count the surface by the surfels alone, which left 0.7 % of
    the ground empty; every point closes it."""
    from skypoint.gl.point_renderers import base, make_point_renderer
    from skypoint.gl.mesh_ids import MeshIDRenderer
    from skypoint.testing.points_synthetic import acquire_points
    from skypoint.scene import make_scene

    v = np.array([[-1000.0, -10.0, 0.0], [1000.0, -10.0, 0.0], [1000.0, 1000.0, 0.0], [-1000.0, 1000.0, 0.0]])
    scene = make_scene(v, [[0, 1, 2], [0, 2, 3]])
    y = np.linspace(0.0, 60.0, 20)
    eyes = np.stack([np.zeros(20), y, np.full(20, 1.7)], axis=1)
    path = make_path(eyes, eyes + [0.0, 50.0, -1.0], resolution=(256, 192), far=2000.0)
    pts = acquire_points(gl_ctx, scene, path, FlatSky())
    cloud = _acquired_cloud(pts, path)
    view = View.from_path(path, 0)
    ids = MeshIDRenderer(gl_ctx, scene, path.resolution)
    ground = ids.render(view).triangle >= 0
    ids.release()
    r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(FlatSky(), 64))
    holes = {}
    for lod in (None, base.LOD_POINTS_PER_PIXEL):
        r.lod = lod
        holes[lod] = (ground & (r.render(view, 1e-2).coverage == 0)).sum() / ground.sum()
    r.release()
    assert r.points_drawn < 0.95 * cloud.n_points      # LOD leaves the far ground's surplus out
    assert holes[None] == 0.0
    # a tenth of the export's budget: what a sparse prefix's 1-px cracks may leave
    assert holes[base.LOD_POINTS_PER_PIXEL] <= 0.1 * EXPORT_HOLE_FRACTION_TOL, holes


@pytest.fixture(scope="module")
def town_points(gl_ctx, townscape):
    """The townscape at 200x120 with points acquired the paper's way on every
    4th frame (synthetic colours: albedo x unshadowed light)."""
    from skypoint.testing.points_synthetic import acquire_points
    from skypoint.sky.model import make_sky, make_sun

    sky = make_sky(12, horizontal_illuminance=16000, sun=make_sun(32, 225, 70000))
    path = dataclasses.replace(townscape.path, resolution=(200, 120))
    pts = acquire_points(gl_ctx, townscape.scene, path, sky, frames=range(0, path.n_frames, 4))
    return townscape.scene, path, sky, pts


@pytest.mark.gl
def test_acquisition_frames_match_the_id_buffer_and_have_no_holes(gl_ctx, town_points):
    """On the frames that acquired the points the image is the ID-buffer
    reference up to the averaging at edges; no mesh pixel lacks a point."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.gl.mesh_ids import MeshIDRenderer
    from skypoint.testing.points_synthetic import triangle_colours
    from skypoint.points.tonemap import exposure_for_sky, to_8bit

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky))
    ids = MeshIDRenderer(gl_ctx, scene, path.resolution)
    tri_rgb, _ = triangle_colours(scene, sky)
    diffs, holes = [], []
    for f in (0, 32, 64):
        g = ids.render(View.from_path(path, f))
        d = path.pixel_directions(f).reshape(-1, 3)
        ref = (sky.luminance(d)[:, None] * sky.colour(d)).reshape(g.world.shape)
        ref[g.triangle >= 0] = tri_rgb[g.triangle[g.triangle >= 0]]
        frame = r.render(View.from_path(path, f), k)
        diffs.append(np.abs(to_8bit(frame.linear, k).astype(float) - to_8bit(ref, k)).mean())
        holes.append(((g.triangle >= 0) & (frame.coverage == 0)).mean())
    r.release()
    ids.release()
    assert max(holes) <= EXPORT_HOLE_FRACTION_TOL
    # the target is EXPORT_MEAN_ABS_TOL_8BIT (2/255); not reached yet, see the constant
    assert np.mean(diffs) <= POINT_FRAME_MEAN_ABS_REGRESSION_8BIT, diffs


@pytest.mark.gl
def test_compute_and_gl_points_agree_on_a_townscape_frame(gl_ctx, town_points):
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.tonemap import exposure_for_sky

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    images = {}
    for method in ("compute", "points"):
        r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky), method)
        images[method] = r.render_srgb(View.from_path(path, 8), k).astype(float)
        r.release()
    # GL_POINTS draws squares around each surfel's ellipse without averaging,
    # overhanging silhouettes (measured 6.2/255); a blank, shifted or unlit
    # frame differs by > 40
    assert np.abs(images["compute"] - images["points"]).mean() < 8.0


@pytest.mark.gl
def test_two_pass_fallback_matches_the_single_pass(gl_ctx, town_points, monkeypatch):
    """A frame drawing more slots than the packed key holds takes the two-pass
    form over whole chunks (no LOD); it shows the same image."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points import pack
    from skypoint.points.tonemap import exposure_for_sky

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky))
    r.lod = None
    view = View.from_path(path, 8)
    single = r.render_srgb(view, k).astype(float)
    monkeypatch.setattr(pack, "PACKED_MAX_SLOTS", pack.BLOCK_POINTS)
    double = r.render_srgb(view, k).astype(float)
    r.release()
    assert np.abs(single - double).mean() < 0.5


@pytest.mark.gl
def test_the_cpu_single_pass_writes_the_compute_shader_s_keys(gl_ctx, town_points):
    """The cpu method's single pass (points_cpu) against points_fast.glsl and
    points_large.glsl on townscape frames: the same pixels covered, and the
    same winner wherever the two orders of float operations put a depth on
    the same side of a key step's edge (a step is ~0.2 % of the depth,
    rounding ~1e-7: a flip per ~1e4 contested pixels)."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.tonemap import exposure_for_sky

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    rs = {m: make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky), m) for m in ("compute", "cpu")}
    for f in (0, 8, 40):
        view = View.from_path(path, f)
        keys = {}
        for m, r in rs.items():
            r.render(view, k)  # linear frames upload the cpu keys for the GL resolve
            keys[m] = np.frombuffer(r._pixels[0].read(), np.uint32).copy()
        covered = keys["compute"] != 0
        assert covered.mean() > 0.5
        assert np.array_equal(covered, keys["cpu"] != 0)
        slot = {m: (~v) & 0xFFFFF for m, v in keys.items()}
        assert (slot["cpu"] == slot["compute"])[covered].mean() >= 0.999
    for r in rs.values():
        r.release()


@pytest.mark.gl
def test_the_cpu_resolve_shows_the_gl_resolve_s_frame(gl_ctx, town_points):
    """The cpu method's display frames (its own resolve, sky and double crack
    fill) against the compute method's, every pixel: equal but for 8-bit
    rounding ties (the sky's sRGB table steps 0.05 of a level) and for the
    pixels whose winner the two single passes' float arithmetic tells apart
    (at most 0.1 %, as test_the_cpu_single_pass_writes_the_compute_shader_s_keys
    bounds them; the cpu's projection is float64, the shader's matrix float32)."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.tonemap import exposure_for_sky

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    rs = {m: make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky), m) for m in ("compute", "cpu")}
    for f in (0, 8, 40, path.n_frames - 1):
        view = View.from_path(path, f)
        a, b = (rs[m].render_srgb(view, k).astype(int) for m in ("compute", "cpu"))
        other_winner = (np.abs(a - b) > 1).any(axis=-1)
        assert other_winner.mean() <= 1e-3, f
        assert np.abs(a - b)[~other_winner].mean() < 0.01, f
    # the frame goes up for a window: what the display target holds is what came back
    w, h = path.resolution
    held = np.frombuffer(rs["cpu"].display_target().read(components=3, alignment=1), np.uint8)
    assert np.array_equal(held.reshape(h, w, 3)[::-1], b)
    for r in rs.values():
        r.release()


@pytest.mark.gl
def test_the_cpu_resolve_closes_a_gap_two_pixels_deep(gl_ctx):
    """test_a_gap_two_pixels_deep_closes_in_the_second_fill on the cpu
    method's display frame: the 2 x 3 gap takes the wall's colour, the 2 x 5
    gap's middle the sky's, as in the GL resolve's frame."""
    from skypoint.gl.point_renderers import make_point_renderer

    view = _view((16, 16))
    gap = {(r, c) for r in (4, 5) for c in (3, 4, 5)} | {(r, c) for r in (10, 11) for c in range(4, 9)}
    cells = [(r, c) for r in range(16) for c in range(16) if (r, c) not in gap]
    pts = [_pixel_point(view, r, c, 10.0) for r, c in cells]
    cloud = make_cloud(pts, [[40.0, 20.0, 10.0]] * len(pts), [1e-4] * len(pts))
    frames = {}
    for m in ("compute", "cpu"):
        r = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64), m)
        r.lod = None
        frames[m] = r.render_srgb(view, 1e-2).astype(int)
        r.release()
    cpu = frames["cpu"]
    wall, sky = cpu[0, 0], cpu[10, 6]
    assert np.abs(wall - sky).max() > 50
    assert np.all(cpu[4:6, 3:6] == wall) and np.all(cpu[10:12, [4, 8]] == wall)
    assert np.all(cpu[10:12, 6] == sky)
    assert np.abs(cpu - frames["compute"]).max() <= 1


def test_auto_picks_the_cpu_single_pass_on_software_gl_and_rejects_unknown_methods(gl_ctx):
    from skypoint.errors import InputError
    from skypoint.gl.context import is_software
    from skypoint.gl.point_renderers import resolve_method

    assert resolve_method(gl_ctx, "auto") == ("cpu" if is_software(gl_ctx) else "compute")
    assert resolve_method(gl_ctx, "points") == "points"
    with pytest.raises(InputError, match="unknown point method 'splats'.*auto"):
        resolve_method(gl_ctx, "splats")


@pytest.mark.gl
def test_the_cpu_method_draws_past_the_packed_key_s_million_slots(gl_ctx):
    """A display frame of more than PACKED_MAX_SLOTS points stays on the cpu
    single pass (its keys hold 32-bit slots): a near red roof whose points
    all sit past slot 2^20 (last in Morton order: the highest z) hides a
    blue ground of 1.1M points; a slot cut to 20 bits would name a blue
    point. The compute method's two-pass fallback shows the same."""
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points import pack

    g = np.linspace(-17.0, 17.0, 1050)  # the view at 50 m: +-18.2 m, so every chunk is drawn
    ground = np.stack([*np.meshgrid(g, g, indexing="ij"), np.zeros((1050, 1050))], axis=-1).reshape(-1, 3)
    r = np.linspace(-3.6, 3.6, 400)  # the view at 10 m: +-3.64 m
    roof = np.stack([*np.meshgrid(r, r, indexing="ij"), np.full((400, 400), 40.0)], axis=-1).reshape(-1, 3)
    pos = np.concatenate([ground, roof])
    rgb = np.concatenate([np.tile([[0.0, 0.0, 50.0]], (len(ground), 1)), np.tile([[50.0, 0.0, 0.0]], (len(roof), 1))])
    fp = np.concatenate([np.full(len(ground), (34 / 1050) ** 2), np.full(len(roof), (7.2 / 400) ** 2)])
    normal = np.tile([[0.0, 0.0, 1.0]], (len(pos), 1))
    view = View(np.array([0.0, 0.0, 50.0]), np.array([0.0, 1.0, 0.0]), 40.0, 1.0, 200.0, (32, 32))
    cloud = make_cloud(pos, rgb, fp, normal=normal, acquired_from=np.broadcast_to(view.eye, pos.shape))
    assert cloud.n_points > pack.PACKED_MAX_SLOTS
    assert np.all(np.flatnonzero(cloud.position[:, 2] > 1.0) >= pack.PACKED_MAX_SLOTS)  # the roof's slots
    frames = {}
    for m in ("cpu", "compute"):
        rend = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64), m)
        rend.lod = None  # every point: 1.26M slots
        frames[m] = rend.render_srgb(view, 1e-2).astype(int)
        assert rend.points_drawn == cloud.n_points
        rend.release()
    f = frames["cpu"]
    roof_px = (np.abs(f[..., 0] - 188) <= 2) & (f[..., 2] < 20)  # 50 x 1e-2 = 0.5 linear: sRGB 188
    assert roof_px.mean() > 0.9  # the rest is the white sky past the roof's edge
    assert not np.any((f[..., 2] > 100) & (f[..., 0] < 100))  # no ground point wins
    assert np.abs(f - frames["compute"]).max() <= 1


@pytest.mark.gl
def test_the_two_pass_fallback_draws_the_lod_prefixes_with_grown_surfels(gl_ctx, town_points, monkeypatch):
    """Frames past PACKED_MAX_SLOTS take the two-pass form over the same LOD
    prefixes, surfels grown (points_raster.glsl reads each chunk's growth):
    with the limit lowered so every townscape frame falls back, LOD draws
    fewer points and the frame stays that of every point (as the single
    pass's LOD does, bench/point_lod.py)."""
    from skypoint.gl.point_renderers import base, make_point_renderer
    from skypoint.points import pack
    from skypoint.points.tonemap import exposure_for_sky, to_8bit

    scene, path, sky, pts = town_points
    cloud = _acquired_cloud(pts, path)
    k = exposure_for_sky(sky)
    monkeypatch.setattr(pack, "PACKED_MAX_SLOTS", 256)
    r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky), "compute")
    fewer = 0
    for f in (0, path.n_frames // 2, path.n_frames - 1):
        view = View.from_path(path, f)
        r.lod = None
        full = r.render(view, k)
        every = r.points_drawn
        r.lod = base.LOD_POINTS_PER_PIXEL
        lod = r.render(view, k)
        fewer += every - r.points_drawn
        assert r.points_drawn <= every
        assert ((full.coverage > 0) != (lod.coverage > 0)).mean() < 1e-3
        assert np.abs(to_8bit(full.linear, k).astype(float) - to_8bit(lod.linear, k)).mean() < 0.5
    r.release()
    assert fewer > 0  # LOD left points out somewhere on the path


@pytest.mark.gl
def test_the_cpu_method_says_when_its_first_frame_compiles(gl_ctx, tmp_path):
    """needs_compiling (play's and export's notice): False once a display
    frame has loaded every loop in this process; True where numba's cache
    is empty (that process only asks: nothing is compiled there)."""
    import os
    import subprocess
    import sys

    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.cpu import needs_compiling

    view = _view()
    cloud = make_cloud([_pixel_point(view, 3, 5, 10.0)], [[40.0, 20.0, 10.0]], [1e-4])
    r = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64), "cpu")
    r.render_srgb(view, 1e-2)
    r.release()
    assert not needs_compiling()
    again = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64), "cpu")
    assert not again.compiles_first_frame
    again.release()
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    ask = "from skypoint.points.cpu import needs_compiling; print(needs_compiling())"
    out = subprocess.run([sys.executable, "-c", ask], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "True"


@pytest.mark.gl
def test_the_cpu_single_pass_draws_facing_squares_as_the_shader_does(gl_ctx, rng):
    """A cloud without normals (facing squares, 1 to 9 px a side) through
    both single passes: the same keys (a square's depth is its centre's,
    so only a step or a box edge within rounding could differ: the centres
    are off the pixel centres, where an even square's edge would be a tie)."""
    from skypoint.gl.point_renderers import make_point_renderer

    view = _view((48, 48))
    w, h = view.resolution
    rows, cols = rng.uniform(-0.5, h - 0.5, 300), rng.uniform(-0.5, w - 0.5, 300)
    dist = rng.uniform(5.0, 40.0, 300)
    pts = [_pixel_point(view, r, c, d) for r, c, d in zip(rows, cols, dist)]
    pix = 2 * np.tan(np.radians(30)) / h * dist  # a pixel's size (m) at each point's depth
    fp = (pix * rng.uniform(0.5, 9.0, 300)) ** 2
    cloud = make_cloud(pts, rng.uniform(1, 100, (300, 3)), fp)
    keys = {}
    for m in ("compute", "cpu"):
        r = make_point_renderer(gl_ctx, cloud, view.resolution, sky_map(FlatSky(), 64), m)
        r.lod = None
        r.render(view, 1e-2)
        keys[m] = np.frombuffer(r._pixels[0].read(), np.uint32).copy()
        r.release()
    assert (keys["compute"] != 0).mean() > 0.5
    assert (keys["cpu"] == keys["compute"]).mean() >= 0.999


def test_the_cpu_log2_is_libm_s_to_a_billionth():
    from skypoint.jit import numba
    from skypoint.points.cpu_keys import fast_log2

    @numba.njit
    def many(x):
        out = np.empty_like(x)
        for i in range(len(x)):
            out[i] = fast_log2(x[i])
        return out

    x = np.concatenate([np.exp2(np.linspace(-30, 30, 20001)), [1.0, 2.0, np.sqrt(2.0), 0.1, 1e5]])
    np.testing.assert_allclose(many(x), np.log2(x), rtol=0, atol=CPU_LOG2_ABS)


def test_the_cpu_float32_log2_is_libm_s_to_the_float32_rounding_of_its_result():
    """The classify loop's depth step: log2 to 2e-7 plus half an ulp of the
    result (a key step is ~1/250 of an octave: < 1e-3 of a step)."""
    from skypoint.jit import numba
    from skypoint.points.cpu_keys import fast_log2_f32

    @numba.njit
    def many(x):
        out = np.empty(len(x), np.float32)
        for i in range(len(x)):
            out[i] = fast_log2_f32(x[i])
        return out

    x = np.concatenate([np.exp2(np.linspace(-30, 30, 20001)), [1.0, 2.0, np.sqrt(2.0), 0.1, 1e5]]).astype(np.float32)
    # either side of sqrt(2), where the mantissa is halved
    edge = np.float32(np.sqrt(2.0)) * np.exp2(np.arange(-20, 21)).astype(np.float32)
    x = np.concatenate([x, edge, np.nextafter(edge, np.float32(0)), np.nextafter(edge, np.float32(np.inf))])
    exact = np.log2(x.astype(np.float64))
    err = np.abs(many(x).astype(np.float64) - exact)
    assert np.all(err <= 2e-7 + 0.5 * np.spacing(np.abs(exact).astype(np.float32)).astype(np.float64) + 1e-12)


@pytest.mark.gl
def test_the_cpu_single_pass_keeps_its_precision_far_from_the_origin(gl_ctx, town_points):
    """A city in national-grid metres: the townscape's points and eyes moved
    400 km (snapped to 1/32 m, float32's step there, so the float32
    positions move exactly) give the cpu keys of the townscape where it
    is. The classify loop projects in float32 relative to the eye, with the
    float64 projection; from the origin in float32 it is centimetres off
    there (a float32 of 4e5 m keeps 3 cm), a quarter pixel at 20 m."""
    from skypoint import defaults
    from skypoint.gl.point_renderers import base, make_point_renderer
    from skypoint.points.cpu import CpuRasteriser
    from skypoint.points import pack
    from skypoint.points.view import lod_chunks

    scene, path, sky, pts = town_points
    snap = lambda a: np.round(np.asarray(a, np.float64) * 32.0) / 32.0  # noqa: E731
    near = dict(pts, position=snap(pts["position"]))
    cloud = _acquired_cloud(near, path)
    packed, surf, _ = pack.pack_points(cloud)
    offset = np.array([400_000.0, 300_000.0, 0.0])
    far_packed = packed.copy()
    far_packed[:, :3] = (packed[:, :3].view(np.float32) + offset.astype(np.float32)).view(np.uint32)
    assert np.array_equal(far_packed[:, :3].view(np.float32) - offset.astype(np.float32),
                          packed[:, :3].view(np.float32))  # moved exactly
    r = make_point_renderer(gl_ctx, cloud, path.resolution, sky_map(sky), "cpu")
    args = (defaults.POINTS.fast_splat_px, base.MEDIUM_PX, defaults.POINTS.key_dist_bias)
    here = CpuRasteriser(packed, surf, True, path.resolution, r._cpu.cube)
    there = CpuRasteriser(far_packed, surf, True, path.resolution, r._cpu.cube)
    for f in (0, 8, 40):
        v = View.from_path(path, f)
        v = View(snap(v.eye), v.target, v.fov_y, v.near, v.far, v.resolution)
        moved = View(v.eye + offset, v.target + offset, v.fov_y, v.near, v.far, v.resolution)
        chunks, drawn = lod_chunks(cloud.chunk_bounds, r._chunk_counts, r._chunk_area, r._chunk_axis_area, v,
                                     r.lod, pack.BLOCK_POINTS)
        blocks = pack.frame_blocks(cloud.chunk_start[chunks], r._chunk_counts[chunks], drawn, base.group_slots())
        a = here.keys(blocks, dict(r._uniform_dict(v, 1.0)), *args).copy()
        b = there.keys(blocks, dict(r._uniform_dict(moved, 1.0)), *args)
        assert (a != 0).mean() > 0.5
        assert (a == b).mean() >= 0.999, f
    r.release()
