"""How far can a residual estimator take database LOD? (the target: >= 3x at <= 1 %)

Every ray of LOD off is cast once for a contiguous run of the boxes path's
points (stride 3: the database's density) and kept: the visibility H_i(p)
of every element at every point, from the engine's own rays (its stratum
directions, its straddle rule). LOD on casts a subset of those same rays
(the kept elements' and the sampled residual's), so every estimator of the
residual can be scored exactly against LOD off, without casting again:

  * sampled T x m: the engine's estimator (the dropped elements sampled
    systematically, in element order, with probability E_i / T, each
    sampled visible one counting T), T = m x the kept threshold (m = 1 is
    the engine's; larger m casts fewer, heavier samples);
  * random order: the same, elements visited in a random order (what
    systematic sampling in a coherent order gains);
  * pooled k: sampled T x m, then the residual's visible fraction pooled over
    the k nearest points of the same plane orientation in Morton order (within
    0.5 m), a ratio estimator (the still's --lod-pool, in point space).

Prints, per mu (a fraction of the exposure white; 1e6: the defaults.LOD.min_elements
floor) and estimator, the fraction of LOD off's rays cast and the mean
|dE|/E of sky lux and of sky + sun. Writes bench/results/lod-estimators.json.

Run: python bench/lod_estimators.py [--points 40000] [--start 150000]
"""
from __future__ import annotations

import argparse
import os
import tomllib

import numpy as np

from _common import machine, write_result
from skypoint.backends import IlluminanceEngine
from skypoint.geometry.morton import morton_order
from skypoint.light.lod import exposure_white, plan_lod, screen_weight
from skypoint.light.raycast import offset_origins
from skypoint.light.sampling import point_hash
from skypoint.light.viewpoints import points_from_path
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky


def visibility_matrix(engine: IlluminanceEngine, points: np.ndarray, normals: np.ndarray):
    """(E (n, N) unshadowed E_i, H (n, N) 0/1 visibility, hash (N,)) from the
    engine's rays (its raycast backend, one sample per element)."""
    vb = engine.visibility
    nf = normals.astype(np.float32)
    e = np.maximum(vb.vectors @ nf.T, 0.0)
    h = point_hash(points)
    cls = (h % np.uint32(vb.strata)).astype(np.int64)
    origins = offset_origins(points, nf)
    return e, vb.rays.visible_fraction(e, vb.geometries(origins, nf, cls)[:1]), h


def systematic(dropped: np.ndarray, T: np.ndarray, start: np.ndarray, order: np.ndarray) -> np.ndarray:
    """(n, N) bool: which dropped E_i (0 where kept) are sampled, probability E_i / T."""
    acc = start.astype(np.float64).copy()
    out = np.zeros(dropped.shape, bool)
    inv = 1.0 / np.maximum(T, 1e-30)
    for r in order:
        a = acc + dropped[r] * inv
        fire = (a >= 1.0) & (dropped[r] > 0)
        acc = a - fire
        out[r] = fire
    return out


def pooled_fraction(D: np.ndarray, U: np.ndarray, points: np.ndarray, normals: np.ndarray, k: int,
                    reach: float = 0.5) -> np.ndarray:
    """(N,) visible fraction of the residual pooled over the k points around each
    one in (plane orientation, Morton) order that share its normal within reach m."""
    key = np.round(normals * 100).astype(np.int64) @ np.array([1, 1000, 1000000])
    rank = np.empty(len(points), np.int64)
    rank[morton_order(points)] = np.arange(len(points))
    order = np.lexsort((rank, key))
    ds, us, ks, ps = D[order], U[order], key[order], points[order]
    num, den = np.zeros(len(points)), np.zeros(len(points))
    idx = np.arange(len(points))
    for off in range(-(k // 2), k // 2 + 1):
        j = np.clip(idx + off, 0, len(points) - 1)
        same = (ks[j] == ks) & (np.linalg.norm(ps[j] - ps, axis=1) < reach) & (j == idx + off)
        num += np.where(same, ds[j], 0.0)
        den += np.where(same, us[j], 0.0)
    out = np.empty(len(points))
    out[order] = np.where(den > 0, num / np.maximum(den, 1e-30), 0.0)
    return out


def study(engine: IlluminanceEngine, pts: np.ndarray, nrm: np.ndarray, weight: np.ndarray, white: float,
          label: str) -> list[dict]:
    """Print the estimators' ray fractions and errors for one run of points; return them as rows."""
    E, H, h = visibility_matrix(engine, pts, nrm)
    sun = engine.evaluate(pts, nrm).sun_lux
    full = (E * H).sum(axis=0)
    ok = full > 1e-6
    total_rays = float((E > 0).sum())
    start = ((h >> np.uint32(8)).astype(np.float64) / 2**24)
    print(f"{len(pts)} points ({label}), {E.shape[0]} elements,"
          f" {np.mean(sun > 0) * 100:.1f} % sunlit | load {os.getloadavg()[0]:.1f}")

    rows = []

    def score(est: np.ndarray, **row) -> str:
        sky_err = np.mean(np.abs(est - full)[ok] / full[ok]) * 100
        tot_err = np.mean(np.abs(est - full) / np.maximum(full + sun, 1e-9)) * 100
        rows.append({"run": label, **row, "sky_rel_err": float(sky_err) / 100, "total_rel_err": float(tot_err) / 100})
        return f"sky {sky_err:5.2f} %, sky + sun {tot_err:5.2f} %"

    index = np.arange(E.shape[0])
    shuffled = np.random.default_rng(5).permutation(E.shape[0])
    for frac in (0.25, 1.0, 1e6):
        plan = plan_lod(E, None, weight, frac * white, columns=True)
        kept = (E >= plan.threshold[None, :]) & (E > 0)
        dropped = np.where(kept, 0.0, E)
        kept_vis = (E * H * kept).sum(axis=0)
        U = dropped.sum(axis=0)
        print(f"mu = white x {frac:g}: {kept.sum() / total_rays:.3f} of the rays kept")
        for m in (1, 2, 4):
            T = plan.threshold * m
            for name, order in (("sampled", index), ("random order", shuffled)):
                if name == "random order" and m != 1:
                    continue
                samp = systematic(dropped, T, start, order)
                D = (H * samp).sum(axis=0) * T
                rays = (kept | samp).sum() / total_rays
                print(f"  {name} T x {m}: {rays:.3f} of the rays, "
                      f"{score(kept_vis + D, mu_fraction=frac, estimator=name, m=m, rays=float(rays))}")
                if name == "sampled" and m > 1:
                    for k in (8, 32):
                        est = kept_vis + U * pooled_fraction(D, U, pts, nrm, k)
                        print(f"  pooled {k}, T x {m}: {rays:.3f} of the rays, "
                              f"{score(est, mu_fraction=frac, estimator=f'pooled {k}', m=m, rays=float(rays))}")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=40_000, help="a contiguous Morton run of this many points")
    ap.add_argument("--start", default="150000,400000,550000",
                    help="where the runs start in Morton order (comma-separated)")
    ap.add_argument("--stride", type=int, default=3)
    args = ap.parse_args()
    info = machine(gl=False)
    rows = []
    s = boxes_sample(300_000)
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    el = split_sky(sky, elements=471)
    vp = points_from_path(s.scene, s.path, stride=args.stride)
    engine = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast")
    morton = morton_order(vp.points)
    for first in (int(v) for v in args.start.split(",")):
        run = morton[first:first + args.points]
        rows += study(engine, vp.points[run], vp.normals[run], screen_weight(vp.lod, engine.alpha)[run],
              exposure_white(el, sky.sun), f"Morton run from {first}, stride {args.stride}")
    engine.close()
    write_result("lod-estimators", {"points": args.points, "stride": args.stride, "rows": rows}, machine_info=info)


if __name__ == "__main__":
    main()
