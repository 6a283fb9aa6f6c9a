"""Direct still renders (issue 7) checked against physics and geometry."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from skypoint.camera.path import make_path
from skypoint.render.still import render_frame
from skypoint.scene import make_scene
from skypoint.sky import make_sky, make_sun, split_sky

from helpers import REPO
from tolerances import (F32_CHAIN_REL, F32_REL, F32_UNIT_ABS, OPEN_PLANE_STILL_REL, SKY_PIXEL_RGB_MEAN_REL, SUN_ON_LIT_GROUND_REL)

pytestmark = pytest.mark.gl

ALBEDO = 0.5


def plane(half: float = 5000.0):
    v = [[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]]
    return v, [[0, 1, 2], [0, 2, 3]]


def with_box(lo, hi):
    """The plane plus one closed box (10 triangles, no bottom)."""
    from skypoint.samples.geometry import boxes

    pv, pt = plane()
    bv, bt = boxes(np.array([lo], float), np.array([hi], float))
    return make_scene(np.concatenate([pv, bv]), np.concatenate([pt, np.asarray(bt) + 4]), albedo=(ALBEDO,) * 3)


@pytest.mark.parametrize("backend", ["raycast", "gpu"])
def test_open_plane_under_uniform_sky_is_L_times_albedo(backend):
    """E = pi L on an unobstructed horizontal plane, so the pixel is albedo * E / pi = albedo * L.
    Tolerance 0.5 %: the elements' sum of L cos dw is exact to quadrature (sky tests), so what
    remains is the float32 accumulation and any self-shadowing, which must be none."""
    L = 3000.0
    sky = make_sky("uniform", zenith_luminance=L)
    v, t = plane()
    scene = make_scene(v, t, albedo=(ALBEDO,) * 3)
    path = make_path([[0, 0, 10]], [[0, 30, 0]], resolution=(48, 32), fov_y=50, near=0.1, far=20000)
    img = render_frame(scene, sky, path, 0, lod=False, elements=split_sky(sky, elements=145), backend=backend)
    ground = np.isfinite(img.lux)
    assert ground.sum() > 0.4 * ground.size
    np.testing.assert_allclose(img.lux[ground], np.pi * L, rtol=OPEN_PLANE_STILL_REL)
    np.testing.assert_allclose(img.linear[ground], ALBEDO * L, rtol=OPEN_PLANE_STILL_REL)
    # the rest is sky: its own luminance
    np.testing.assert_allclose(img.linear[~ground].sum(axis=-1) / 3, L, rtol=SKY_PIXEL_RGB_MEAN_REL)


def box_shadow_truth(points: np.ndarray, sun_dir: np.ndarray, lo, hi) -> np.ndarray:
    """True where the ray from a ground point towards the sun passes through the box (slab test)."""
    inv = 1.0 / sun_dir
    t0 = (np.asarray(lo) - points) * inv
    t1 = (np.asarray(hi) - points) * inv
    tmin = np.minimum(t0, t1).max(axis=1)
    tmax = np.maximum(t0, t1).min(axis=1)
    return (tmax >= np.maximum(tmin, 0.0))


@pytest.mark.parametrize("backend", ["raycast", "gpu"])
def test_box_sun_shadow_falls_where_the_geometry_says(backend):
    lo, hi = (-1.0, -1.0, 0.0), (1.0, 1.0, 4.0)
    scene = with_box(lo, hi)
    sun = make_sun(40.0, 135.0, 80000.0)
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=sun)
    path = make_path([[0, 0, 40]], [[0, 0.001, 0]], resolution=(96, 96), fov_y=40, near=1, far=200)
    img = render_frame(scene, sky, path, 0, lod=False, elements=split_sky(sky, elements=60), backend=backend)
    d = path.pixel_directions(0)
    t = -path.eyes[0][2] / d[..., 2]
    ground_pts = path.eyes[0] + t[..., None] * d
    on_ground = (np.abs(ground_pts[..., 0]) > 1.05) | (np.abs(ground_pts[..., 1]) > 1.05)
    truth = box_shadow_truth(ground_pts.reshape(-1, 3), sun.direction, lo, hi).reshape(96, 96)
    # away from the shadow's edge: the truth is the same one pixel (0.3 m here) either side
    pad = np.pad(truth, 1, mode="edge")
    stable = np.all([np.roll(np.roll(pad, dy, 0), dx, 1)[1:-1, 1:-1] == truth
                     for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    sel = on_ground & stable
    assert truth[sel].sum() > 50  # the shadow is in view (about 130 pixels of 0.09 m^2)
    shadowed = img.sun_lux < 1.0
    assert np.mean(shadowed[sel] == truth[sel]) >= 0.995
    lit = sel & ~truth
    np.testing.assert_allclose(img.sun_lux[lit], 80000.0 * np.sin(np.radians(40.0)), rtol=SUN_ON_LIT_GROUND_REL)


def test_lod_on_vs_off_differ_by_at_most_2_of_255(small_boxes):
    """Issue 7: mean 8-bit difference of LOD vs every element <= 2/255 on the boxes sample."""
    from skypoint.points.tonemap import exposure_for_sky, to_8bit
    import tomllib
    from skypoint.sky import sky_from_dict

    sky = sky_from_dict(tomllib.loads(small_boxes.sky_toml))
    path = dataclasses.replace(small_boxes.path, resolution=(96, 96))
    elements = split_sky(sky, elements=120)
    k = exposure_for_sky(sky)
    full = to_8bit(render_frame(small_boxes.scene, sky, path, 10, lod=False, elements=elements).linear, k)
    lod = render_frame(small_boxes.scene, sky, path, 10, lod=True, elements=elements)
    diff = np.abs(full.astype(int) - to_8bit(lod.linear, k).astype(int))
    assert diff.mean() <= 2.0
    assert lod.elements_used[lod.elements_used > 0].mean() < 120  # LOD really dropped elements


def test_pixel_granularity_lod_drops_more_and_stays_within_2_of_255(small_boxes):
    """LOD per pixel sample (each pixel as a database point) at 4x the default mu
    (the exposure white): still within the issue's 2/255 mean, with far fewer
    elements evaluated one by one."""
    import tomllib

    from skypoint.light.lod import default_mu
    from skypoint.points.tonemap import exposure_for_sky, to_8bit
    from skypoint.sky import sky_from_dict

    sky = sky_from_dict(tomllib.loads(small_boxes.sky_toml))
    path = dataclasses.replace(small_boxes.path, resolution=(96, 96))
    elements = split_sky(sky, elements=120)
    k = exposure_for_sky(sky)
    full = render_frame(small_boxes.scene, sky, path, 10, lod=False, elements=elements)
    mu = 4 * default_mu(elements, sky.sun, "sampled")
    px = render_frame(small_boxes.scene, sky, path, 10, lod=True, elements=elements, granularity="pixel", mu=mu)
    diff = np.abs(to_8bit(full.linear, k).astype(int) - to_8bit(px.linear, k).astype(int))
    assert diff.mean() <= 2.0
    used_full = full.elements_used[full.elements_used > 0].mean()
    assert px.elements_used[px.elements_used > 0].mean() < 0.8 * used_full
    with pytest.raises(Exception, match="unknown LOD granularity"):
        render_frame(small_boxes.scene, sky, path, 10, granularity="vertex")


def test_adaptive_shadow_maps_sharpen_near_shadows():
    """Two view regions (near, far) against one map over the whole view: near the eye the
    band along the sun-shadow edge where the map disagrees with the exact (ray-cast)
    shadow is narrower — the edge is sharper."""
    from skypoint.samples.geometry import boxes

    rng = np.random.default_rng(3)
    lo = np.column_stack([rng.uniform(-400, 400, (60, 2)), np.zeros(60)])
    hi = lo + np.column_stack([rng.uniform(3, 8, (60, 2)), rng.uniform(4, 20, 60)])
    near_lo, near_hi = np.array([[-1.0, 12.0, 0.0]]), np.array([[1.0, 13.0, 3.0]])
    bv, bt = boxes(np.concatenate([lo, near_lo]), np.concatenate([hi, near_hi]))
    pv, pt = plane(800.0)
    scene = make_scene(np.concatenate([pv, bv]), np.concatenate([pt, bt + 4]))
    sun = make_sun(35.0, 340.0, 80000.0)  # behind the box: its shadow falls towards the eye
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=sun)
    elements = split_sky(sky, elements=8)
    path = make_path([[0, 0, 2.0]], [[0, 14, 0.0]], resolution=(128, 96), fov_y=60, near=0.3, far=2000)
    exact = render_frame(scene, sky, path, 0, lod=False, elements=elements, backend="raycast").sun_lux < 1
    near = np.zeros_like(exact)
    near[48:] = True  # the lower half of the image: the ground near the eye
    # edge pixels of the exact shadow in the near half: where a neighbour differs
    edge = near & ((exact != np.roll(exact, 1, 0)) | (exact != np.roll(exact, 1, 1)))
    assert edge.sum() > 20
    width = {}
    for regions in (1, 2):
        gpu = render_frame(scene, sky, path, 0, lod=False, elements=elements, backend="gpu", n_regions=regions)
        wrong = np.sum((gpu.sun_lux < 1)[near] != exact[near])
        width[regions] = wrong / edge.sum()  # mean width (pixels) of the band where the map is wrong
    assert width[2] < width[1], width


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def town_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("town")
    subprocess.run([sys.executable, "-m", "skypoint", "sample", "townscape", "--out", str(d)], check=True,
                   capture_output=True)
    import json

    data = json.loads((d / "path.json").read_text())
    data["resolution"] = [64, 40]
    (d / "path.json").write_text(json.dumps(data))
    return d


def test_render_cli_writes_exr_with_lux_and_png(town_files, tmp_path):
    from skypoint.render.frames_io import read_exr

    base = [str(town_files / "scene.obj"), "--sky", str(town_files / "sky.toml"), "--path",
            str(town_files / "path.json"), "--frame", "30", "--elements", "40"]
    res = run_cli("render", *base, "--out", str(tmp_path / "a.exr"))
    assert res.returncode == 0, res.stderr
    ch = read_exr(tmp_path / "a.exr")
    assert {"R", "G", "B", "lux"} <= set(ch) and ch["lux"].shape == (40, 64)
    assert ch["lux"].max() > 10_000  # sunlit surfaces are in view
    res = run_cli("render", *base, "--out", str(tmp_path / "f.png"), "--falsecolour", "--contour")
    assert res.returncode == 0, res.stderr
    from PIL import Image

    assert Image.open(tmp_path / "f.png").size[1] == 40


@pytest.mark.parametrize("extra, message", [
    (["--frame", "500", "--out", "OUT/a.png"], "frame 500 is out of range: the path has frames 0..71"),
    (["--frame", "1", "--out", "OUT/a.jpg"], "unknown output extension '.jpg'; valid: .png, .exr"),
    (["--frame", "1", "--out", "/proc/nope/a.png"], "cannot write"),
])
def test_render_bad_input_is_one_line(town_files, tmp_path, extra, message):
    extra = [e.replace("OUT", str(tmp_path)) for e in extra]
    res = run_cli("render", str(town_files / "scene.obj"), "--sky", str(town_files / "sky.toml"), "--path",
                  str(town_files / "path.json"), *extra)
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_more_samples_smooth_the_skylight():
    """The canyon floor's skylight varies slowly, so pixel-to-pixel jumps are sampling
    noise: 8 jittered samples per element cut it by about sqrt(8); ask for at least 2x."""
    from skypoint.scene import load_scene

    scene = load_scene(REPO / "samples" / "canyon" / "scene.obj")
    sky = make_sky("uniform", zenith_luminance=1000.0)
    elements = split_sky(sky, elements=145)
    path = make_path([[0, -30, 6]], [[0, 10, 0]], resolution=(64, 48), fov_y=40, near=0.1, far=500)
    noise = {}
    for samples in (1, 8):
        # the direct light's sampling noise (bounces 0: the reflected light's patches are the same at both)
        lux = render_frame(scene, sky, path, 0, lod=False, elements=elements, backend="raycast", samples=samples,
                           bounces=0).lux
        floor = lux[30:, 20:44]
        noise[samples] = np.nanmean(np.abs(np.diff(floor, axis=1)))
    assert noise[8] < 0.5 * noise[1], noise


def _boxes_frame(small_boxes, size=96):
    import tomllib

    from skypoint.sky import sky_from_dict

    sky = sky_from_dict(tomllib.loads(small_boxes.sky_toml))
    return sky, dataclasses.replace(small_boxes.path, resolution=(size, size))


def test_compiled_still_loop_is_the_engines_full_image(small_boxes):
    """Without LOD the still's compiled loop (still_pooled.pooled_light) casts the engine's
    rays: the same light to float rounding, through Embree packets and through a ray buffer."""
    from skypoint.backends import IlluminanceEngine
    from skypoint.render.still import pixel_lod, surface_pixels
    from skypoint.light.still_pooled import pooled_light

    sky, path = _boxes_frame(small_boxes)
    elements = split_sky(sky, elements=120)
    eng = render_frame(small_boxes.scene, sky, path, 10, lod=False, elements=elements, backend="raycast", fused=False)
    fast = render_frame(small_boxes.scene, sky, path, 10, lod=False, elements=elements, backend="raycast")
    ground = np.isfinite(eng.lux)
    np.testing.assert_allclose(fast.lux[ground], eng.lux[ground], rtol=F32_CHAIN_REL)
    np.testing.assert_array_equal(fast.elements_used, eng.elements_used)
    assert fast.sky_rays == int(eng.elements_used.sum())
    # LOD with the pooled residual: the buffered path casts the same rays as the packets
    surf = surface_pixels(small_boxes.scene, path, 10)
    engine = IlluminanceEngine(small_boxes.scene, elements, sky.sun, "raycast")
    lod = pixel_lod(surf, path.centre_pixel_solid_angle)
    a, ca = pooled_light(engine.visibility, surf, (96, 96), lod, engine.mu, 1 / path.centre_pixel_solid_angle, 5,
                         buffered=False)
    b, cb = pooled_light(engine.visibility, surf, (96, 96), lod, engine.mu, 1 / path.centre_pixel_solid_angle, 5,
                         buffered=True)
    assert ca == cb and ca["rays"] < 0.5 * fast.sky_rays
    np.testing.assert_allclose(a.sky_rgb, b.sky_rgb, rtol=F32_REL, atol=F32_UNIT_ABS)


def test_pooled_residual_open_plane_is_exact():
    """Nothing occludes an open plane, so the pooled visible fraction is 1 and the
    pooled LOD still gives pi L albedo / pi exactly, with most elements dropped."""
    L = 3000.0
    sky = make_sky("uniform", zenith_luminance=L)
    v, t = plane()
    scene = make_scene(v, t, albedo=(ALBEDO,) * 3)
    path = make_path([[0, 0, 10]], [[0, 30, 0]], resolution=(48, 32), fov_y=50, near=0.1, far=20000)
    img = render_frame(scene, sky, path, 0, lod=True, elements=split_sky(sky, elements=145), backend="raycast",
                       granularity="pixel", pool=5)
    ground = np.isfinite(img.lux)
    assert img.elements_used[ground].max() < 145
    np.testing.assert_allclose(img.lux[ground], np.pi * L, rtol=OPEN_PLANE_STILL_REL)


def test_pooled_residual_lod_within_2_of_255_with_a_fraction_of_the_rays(small_boxes):
    """Issue 7's still target on the small boxes: per-pixel LOD with the residual's
    shadowing pooled over 5 x 5 pixels of one plane (--lod-pool 5) against every
    element: mean 8-bit difference <= 2/255, and the sky mean (per plane orientation)
    unbiased within 1 %, at well under a quarter of the full image's rays."""
    from skypoint.points.tonemap import exposure_for_sky, to_8bit

    sky, path = _boxes_frame(small_boxes, 128)
    elements = split_sky(sky, elements=120)
    k = exposure_for_sky(sky)
    full = render_frame(small_boxes.scene, sky, path, 10, lod=False, elements=elements, backend="raycast")
    pooled = render_frame(small_boxes.scene, sky, path, 10, lod=True, elements=elements, backend="raycast",
                          granularity="pixel", pool=5)
    diff = np.abs(to_8bit(full.linear, k).astype(int) - to_8bit(pooled.linear, k).astype(int))
    assert diff.mean() <= 2.0
    assert pooled.sky_rays < 0.25 * full.sky_rays
    geo = np.isfinite(full.sky_lux)
    assert abs(np.mean(pooled.sky_lux[geo]) / np.mean(full.sky_lux[geo]) - 1) < 0.01
    with pytest.raises(Exception, match="odd number"):
        render_frame(small_boxes.scene, sky, path, 10, granularity="pixel", pool=4)


def test_render_cli_lod_pool(town_files, tmp_path):
    base = [str(town_files / "scene.obj"), "--sky", str(town_files / "sky.toml"), "--path",
            str(town_files / "path.json"), "--frame", "30", "--elements", "40", "--backend", "raycast"]
    res = run_cli("render", *base, "--lod-granularity", "pixel", "--lod-pool", "5", "--out", str(tmp_path / "p.png"))
    assert res.returncode == 0, res.stderr
    res = run_cli("render", *base, "--lod-pool", "4", "--out", str(tmp_path / "q.png"))
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--lod-pool must be an odd number" in lines[0], res.stderr
    # pooling is the ray caster's, with one visibility sample per element
    for extra, message in ((["--backend", "gpu"], "--lod-pool needs the raycast backend"),
                           (["--samples", "4"], "--lod-pool needs one visibility sample per element")):
        out = tmp_path / f"r{len(extra[1])}.png"
        res = run_cli("render", *base, *extra, "--lod-granularity", "pixel", "--lod-pool", "5", "--out", str(out))
        assert res.returncode != 0
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0], res.stderr
        assert not out.exists()


def test_render_cli_default_lod_is_pooled_per_pixel_and_says_so(town_files, tmp_path):
    """Issue 25: `render` without LOD options takes per-pixel LOD pooled 5 x 5
    on the ray caster (faster than per polygon, within 0.5/255: bench/still.py),
    the paper's per-polygon LOD where it cannot pool, and names it."""
    base = [str(town_files / "scene.obj"), "--sky", str(town_files / "sky.toml"), "--path",
            str(town_files / "path.json"), "--frame", "30", "--elements", "40"]
    cases = ((["--backend", "raycast"], "LOD per pixel, pooled 5x5"),
             (["--backend", "raycast", "--samples", "2"], "LOD per polygon"),
             (["--backend", "raycast", "--lod-granularity", "polygon"], "LOD per polygon"),
             (["--backend", "raycast", "--no-lod"], "LOD off"))
    for k, (extra, said) in enumerate(cases):
        res = run_cli("render", *base, *extra, "--out", str(tmp_path / f"d{k}.png"))
        assert res.returncode == 0, res.stderr
        line = [x for x in res.stderr.splitlines() if x.startswith("wrote")]
        assert len(line) == 1 and line[0].endswith(said), res.stderr
