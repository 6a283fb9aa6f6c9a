"""The compiled ray-buffer loops against their definition in plain numpy."""
from __future__ import annotations

import numpy as np

from skypoint.light.ray_kernels import count_pairs, drop_below, element_rays, pair_rays, scale_pairs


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
    element_rays(et, offsets, origins, normals, table, cls, straddle, rep, rays)
    row, pt = np.nonzero(et)                       # row-major, like the kernel
    assert offsets[-1] == len(row)
    assert np.array_equal(rays[:, :3], origins[pt])
    d = table[row, cls[pt]]
    # a small E_i (straddling element) whose stratum lies behind the plane takes the centre
    swap = (et[row, pt] < straddle[row]) & (np.einsum("ij,ij->i", d, normals[pt]) <= 0)
    d[swap] = rep[row[swap]]
    assert swap.any() and (~swap).any()
    assert np.array_equal(rays[:, 3:], d)


def test_scale_pairs_and_drop_below_follow_the_same_order():
    et, *_ = _case(1)
    offsets = count_pairs(et)
    row, pt = np.nonzero(et)
    hit = np.random.default_rng(2).uniform(size=len(row)) < 0.5
    want = et.copy()
    want[row[hit], pt[hit]] = 0.0
    scale_pairs(et, offsets, ~hit)
    assert np.array_equal(et, want)
    # drop_below: energies under each point's threshold go into their cell's sum
    et2, *_ = _case(3)
    thr = np.random.default_rng(4).uniform(0, 8, et2.shape[1]).astype(np.float32)
    cell = np.array([0, 1, 1, 2, 0, 2, 1])
    low = et2 < thr[None, :]
    want_dropped = np.stack([np.where(low & (cell[:, None] == c), et2, 0).sum(axis=0) for c in range(3)])
    kept = np.where(low, 0.0, et2)
    dropped = drop_below(et2, thr, cell, 3)
    assert np.array_equal(et2, kept)
    assert np.allclose(dropped, want_dropped, rtol=1e-6)


def test_pair_rays_mirror_directions_behind_the_plane():
    et, origins, normals, table, cls, _ = _case(5)
    lin = np.flatnonzero(et)
    n = et.shape[1]
    rays = np.empty((len(lin), 6), np.float32)
    pair_rays(lin, n, origins, normals, table, cls, rays)
    row, pt = lin // n, lin % n
    d = table[row, cls[pt]].astype(np.float64)
    dot = np.einsum("ij,ij->i", d, normals[pt])
    m = d - 2 * np.minimum(dot, 0)[:, None] * normals[pt]
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    assert np.array_equal(rays[:, :3], origins[pt])
    assert np.allclose(rays[:, 3:], m, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", rays[:, 3:], normals[pt]) >= -1e-6)
