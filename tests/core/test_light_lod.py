"""LOD maths (paper §3.3) and sampling helpers: pure numpy, no GL."""
from __future__ import annotations

import sys

import numpy as np

from skypoint.light.lod import plan_lod, screen_weight
from skypoint.light.regions import grid_regions, view_regions
from skypoint.light.result import LodInputs
from skypoint.light.sampling import point_hash, strata_directions
from skypoint.sky import make_sky, split_sky

from tolerances import F64_REL


def test_plan_lod_keeps_the_smallest_j_meeting_mu():
    # one point, contributions 50, 30, 15, 5 lux (sum 100), weight 1 pixel
    e = np.array([[5.0, 50.0, 15.0, 30.0]], np.float32)
    n = np.array([[0.0, 0.0, 1.0]])
    # residuals after keeping 1, 2, 3: 50, 20, 5 -> mu = 21 keeps 2 (R = 20 < 21)
    plan = plan_lod(e, n, np.array([1.0]), mu=21.0, min_elements=0)
    assert plan.used[0] == 2
    kept = e[0] >= plan.threshold[0]
    assert set(np.flatnonzero(kept)) == {1, 3}
    # without LOD every positive element is evaluated
    assert plan_lod(e, n, None, 21.0).used[0] == 4
    # a point 10x farther has 1/100 the weight: R < 2100 lets it keep none
    assert plan_lod(e, n, np.array([0.01]), mu=21.0, min_elements=0).used[0] == 0
    # ... unless min_elements keeps the brightest ones for the ambient estimate
    assert plan_lod(e, n, np.array([0.01]), mu=21.0, min_elements=2).used[0] == 2


def test_screen_weight_is_pixels_covered():
    # 1 m^2 facing the viewer at 100 m subtends 1e-4 sr; at 1e-6 sr per pixel: 100 pixels
    w = screen_weight(LodInputs(np.array([100.0]), np.array([1.0]), np.array([1.0])), alpha=1e6)
    assert np.isclose(w[0], 100.0, rtol=F64_REL)


def test_strata_directions_lie_inside_their_elements():
    el = split_sky(make_sky("uniform", zenith_luminance=1.0), elements=145)
    t = strata_directions(el)
    z = np.arccos(np.clip(t[..., 2], -1, 1))
    assert np.all(z >= el.bounds[:, None, 0] - 1e-6) and np.all(z <= el.bounds[:, None, 1] + 1e-6)


def test_point_hash_depends_on_position_only():
    rng = np.random.default_rng(3)
    p = rng.uniform(-500, 500, (1000, 3))
    h = point_hash(p)
    perm = rng.permutation(len(p))
    assert np.array_equal(point_hash(p[perm]), h[perm])
    # 16 classes are used about equally (1000/16 = 62 each, Poisson sd ~8)
    counts = np.bincount(h % 16, minlength=16)
    assert counts.min() > 30 and counts.max() < 100


def test_regions_partition_the_points():
    rng = np.random.default_rng(4)
    p = rng.uniform(-300, 300, (20000, 3))
    regions = grid_regions(p, max_points=3000, min_size=1.0)
    allidx = np.sort(np.concatenate(regions))
    assert np.array_equal(allidx, np.arange(len(p))) and max(map(len, regions)) <= 3000
    near, far = view_regions(p, np.zeros(3), 2)
    assert np.linalg.norm(p[near], axis=1).max() <= np.linalg.norm(p[far], axis=1).min()


def test_lod_maths_and_raycast_need_no_gl():
    # STYLE: two tiers; the engine, LOD maths and raycast backend import no moderngl
    import subprocess

    code = ("import sys, numpy as np; from skypoint.light.illuminance import IlluminanceEngine; "
            "from skypoint.sky import make_sky, split_sky; from skypoint.scene import make_scene; "
            "e = IlluminanceEngine(make_scene(np.eye(3), np.array([[0, 1, 2]])), "
            "split_sky(make_sky('uniform', zenith_luminance=1.0), elements=20), None); "
            "e.evaluate(np.zeros((1, 3)) + 5, np.array([[0, 0, 1.0]])); print('moderngl' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_plan_lod_layouts_and_shared_normals_agree():
    # the three ways to plan (points-major rows, element-major columns, one sort
    # per shared normal) are one rule: same j_p and threshold for every point
    rng = np.random.default_rng(3)
    v = rng.normal(size=(200, 3))
    v[:, 2] = np.abs(v[:, 2])
    v *= 100.0 / np.linalg.norm(v, axis=1, keepdims=True)
    facets = rng.normal(size=(12, 3))
    facets /= np.linalg.norm(facets, axis=1, keepdims=True)
    normals = facets[rng.integers(0, len(facets), 3000)].astype(np.float32)
    et = np.maximum(v.astype(np.float32) @ normals.T, 0.0)          # (n, N) element-major
    weight = rng.uniform(0.01, 30.0, normals.shape[0])
    for mu in (0.0, 50.0, 2000.0, 1e6):
        rows = plan_lod(np.ascontiguousarray(et.T), None, weight, mu)
        cols = plan_lod(et, None, weight, mu, columns=True)
        shared = plan_lod(et, normals, weight, mu, columns=True)
        for other in (cols, shared):
            assert np.array_equal(rows.used, other.used)
            assert np.array_equal(rows.threshold, other.threshold)
        # the kept set is what the threshold says, and dropping respects the allowance
        kept = et >= rows.threshold[None, :]
        assert np.array_equal(((et > 0) & kept).sum(axis=0), rows.used)
        residual = np.where(kept, 0.0, et).sum(axis=0)
        floor = rows.used == np.minimum(16, (et > 0).sum(axis=0))   # min_elements may keep more
        assert np.all((residual * weight <= mu * (1 + 1e-5)) | floor)


def test_shadow_map_counts_tiles_and_sparse_regions():
    """Issue 25's fixes, without GL: jittered maps shared by energy, Bayer-ordered
    strata, tiles fitted to a region's footprint, sparse points split to max_size."""
    from skypoint.gl.gpu_visibility import fitted_size, map_counts, progressive_strata

    energy = np.array([1.0, 1.0, 2.0, 100.0])
    k = map_counts(energy, samples=1, mean=2.0)
    assert np.all(k >= 1) and np.all(k <= 16) and k[3] == k.max() and k[0] == 1
    assert np.all(map_counts(energy, samples=3, mean=0.0) == 3)
    order = progressive_strata(16)
    assert sorted(order.tolist()) == list(range(16))
    quadrant = {(int(i % 4) // 2, int(i // 4) // 2) for i in order[:4]}
    assert len(quadrant) == 4                       # the first four: one per 2 x 2 quadrant
    assert fitted_size(0.0, 0.05, 256) == 32 and fitted_size(12.8, 0.05, 256) == 256
    assert fitted_size(3.0, 0.05, 256) == 64 and fitted_size(1000.0, 0.05, 256) == 256
    rng = np.random.default_rng(1)
    p = np.column_stack([rng.uniform(0, 400, 300), rng.uniform(0, 400, 300), np.zeros(300)])
    regions = grid_regions(p, max_size=12.8, min_points=1)
    assert sum(len(r) for r in regions) == 300
    assert max(np.ptp(p[r, :2], axis=0).max() for r in regions) <= 12.8
