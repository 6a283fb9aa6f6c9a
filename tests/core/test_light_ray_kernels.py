"""The compiled ray-buffer loops against their definition in plain numpy."""
from __future__ import annotations

import numpy as np
import pytest

from skypoint.light.ray_kernels import count_pairs, element_rays, ray_geometry, scale_pairs, thin_below, weighted_sums


def _case(seed: int = 0, rows: int = 7, n: int = 50, strata: int = 4):
    rng = np.random.default_rng(seed)
    et = rng.uniform(0.0, 10.0, (rows, n)).astype(np.float32)
    et[rng.uniform(size=et.shape) < 0.4] = 0.0
    origins = rng.normal(size=(n, 3)).astype(np.float32)
    normals = rng.normal(size=(n, 3)).astype(np.float32)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    table = rng.normal(size=(rows, strata, 3)).astype(np.float32)
    table /= np.linalg.norm(table, axis=2, keepdims=True)
    cls = rng.integers(0, strata, n).astype(np.int64)
    rep = rng.normal(size=(rows, 3)).astype(np.float32)
    rep /= np.linalg.norm(rep, axis=1, keepdims=True)
    return et, origins, normals, table, cls, rep


def test_element_rays_are_the_nonzero_pairs_in_row_major_order():
    et, origins, normals, table, cls, rep = _case()
    straddle = np.full(len(et), 5.0, np.float32)
    offsets = count_pairs(et)
    rays = np.empty((offsets[-1], 6), np.float32)
    element_rays(et, offsets, ray_geometry(origins, normals, table, cls, straddle, rep), rays)
    row, pt = np.nonzero(et)                       # row-major, like the kernel
    assert offsets[-1] == len(row)
    assert np.array_equal(rays[:, :3], origins[pt])
    d = table[row, cls[pt]]
    # a small E_i (straddling element) whose stratum lies behind the plane takes the centre
    swap = (et[row, pt] < straddle[row]) & (np.einsum("ij,ij->i", d, normals[pt]) <= 0)
    d[swap] = rep[row[swap]]
    assert swap.any() and (~swap).any()
    assert np.array_equal(rays[:, 3:], d)


def test_scale_pairs_follow_the_ray_order():
    et, *_ = _case(1)
    offsets = count_pairs(et)
    row, pt = np.nonzero(et)
    hit = np.random.default_rng(2).uniform(size=len(row)) < 0.5
    want = et.copy()
    want[row[hit], pt[hit]] = 0.0
    scale_pairs(et, offsets, ~hit)
    assert np.array_equal(et, want)


def test_thinning_keeps_the_bright_and_samples_the_dim_without_bias():
    rng = np.random.default_rng(4)
    rows, n = 300, 2000
    e = rng.uniform(0.0, 10.0, (rows, 1)).astype(np.float32)
    et = np.repeat(e, n, axis=1)                      # n points with the same E_i
    thr = np.full(n, 6.0, np.float32)
    colour = np.ones((rows, 3))
    offset = rng.uniform(0.0, 1.0, n).astype(np.float32)
    thin_below(et, thr, offset)
    assert np.array_equal(et[e[:, 0] >= 6.0], np.repeat(e[e[:, 0] >= 6.0], n, axis=1))   # kept as they are
    dim = e[:, 0] < 6.0
    # each point samples about sum(E_i / thr) of the dim ones (systematic: within 1)
    expect = float(e[dim, 0].sum() / 6.0)
    assert np.all(np.abs((et[dim] > 0).sum(axis=0) - expect) <= 1.0)
    # a sampled one counts thr: every point's weighted sum estimates the full sum
    est = weighted_sums(et, thr, colour)[:, 0]
    assert np.all(np.abs(est - e.sum()) <= 6.0 + 1e-3)       # off by at most one sample
    assert abs(est.mean() - e.sum()) < 0.01 * e[dim].sum()   # and unbiased over start offsets


def test_embree_packets_agree_with_open3d_ray_by_ray():
    # the two ray engines are two bindings of Embree: same BVH answers, ray for ray,
    # for coherent runs (one direction, neighbouring origins) and for scattered rays
    from skypoint.light.rays import ray_caster
    from skypoint.samples.boxes import boxes_sample

    scene = boxes_sample(3000, seed=1).scene
    rng = np.random.default_rng(7)
    lo, hi = scene.bounds
    origins = rng.uniform(lo, hi, (20000, 3)).astype(np.float32)
    origins[:, 2] = rng.uniform(0.05, 30.0, len(origins))
    d = rng.normal(size=(20000, 3))
    d[:, 2] = np.abs(d[:, 2])
    d[:10000] = d[0]                                   # a coherent run
    rays = np.hstack([origins, (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)])
    embree = ray_caster(scene, engine="embree").occluded(rays)
    open3d = ray_caster(scene, engine="open3d").occluded(rays)
    assert 0.05 < embree.mean() < 0.95                 # the rays meet geometry often, and not always
    assert np.array_equal(embree, open3d)
    # the stills' faster BVH build is another tree over the same triangles: the same answers
    medium = ray_caster(scene, engine="embree", quality="medium").occluded(rays)
    assert np.array_equal(embree, medium)
    with pytest.raises(ValueError, match="BVH quality"):
        ray_caster(scene, engine="embree", quality="best")
    assert len(ray_caster(scene, engine="embree").occluded(rays[:5])) == 5   # a partial packet
