"""Where the pooled LOD residual helps and where it hurts (the database LOD
target: >= 3x at <= 1 %).

For each sample's database points (acquired along its own camera path, as
`skypoint preprocess` would), LOD off, LOD with the sampled residual (the
default) and LOD with the pooled one (`--lod-residual pooled`) are timed on
one engine each (best of --repeat) and scored against a converged reference
(16 rays per element) on a random subset: the mean |dE|/E of sky lux, the
energy-weighted error sum |dE| / sum E, and the share of points more than
20 % off (where pooling took a neighbour's sky). The townscape's mean is
dominated by its few points with under 1 % of their open sky (relative
errors of several times there), so a small subset's mean spreads between
draws, hence the 100k default. Writes bench/results/lod-pooled.json.

    python bench/lod_pooled.py [--samples boxes,townscape] [--reference-points 100000] [--repeat 1]

boxes: the paper workload (block buildings); townscape: arcades, overhangs
and narrow gaps at 400x240, where a plane's points are in and out of shade
within a pooling window.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from _common import machine, write_result
from skypoint.db import open_database
from skypoint.preprocess import preprocess
from skypoint.backends import IlluminanceEngine
from skypoint.light.result import LodInputs
from skypoint.sky import sky_from_dict, split_sky


def database_points(sample):
    """(points, normals, LodInputs, pixel solid angle) of the sample's path, acquired into a scratch database."""
    with tempfile.TemporaryDirectory() as d:
        db = Path(d) / "p.db"
        preprocess(sample.scene, sample.path, db)
        with open_database(db) as h:
            c = h.read(["position", "normal", "nearest_distance", "footprint", "cos_view"])
            omega = h.camera_path().centre_pixel_solid_angle
    lod = LodInputs(*(c[k].astype(np.float64) for k in ("nearest_distance", "footprint", "cos_view")))
    return c["position"].astype(np.float64), c["normal"].astype(np.float64), lod, omega


def study(name: str, sample, n_ref: int, repeat: int) -> list[dict]:
    """Print one sample's rows and return them."""
    sky = sky_from_dict(tomllib.loads(sample.sky_toml))
    el = split_sky(sky, elements=471)
    p, n, lod, omega = database_points(sample)
    sub = np.sort(np.random.default_rng(0).choice(len(p), min(n_ref, len(p)), replace=False))
    ref = IlluminanceEngine(sample.scene, el, sky.sun, backend="raycast", samples=16,
                            pixel_solid_angle=omega).evaluate(p[sub], n[sub])
    ok = ref.sky_lux > 1.0
    print(f"[{name}] {sample.scene.n_triangles} triangles, {len(p)} points, path at"
          f" {sample.path.resolution[0]}x{sample.path.resolution[1]} | load {os.getloadavg()[0]:.1f}")
    base, rows = None, []
    for label, residual, use_lod in (("LOD off", "auto", False), ("sampled", "sampled", True),
                                    ("pooled", "pooled", True)):
        eng = IlluminanceEngine(sample.scene, el, sky.sun, backend="raycast", residual=residual,
                                pixel_solid_angle=omega)
        warm = slice(0, 3000)
        eng.evaluate(p[warm], n[warm], LodInputs(lod.distance[warm], lod.footprint[warm], lod.cos_view[warm]))
        dt = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            r = eng.evaluate(p, n, lod if use_lod else None)
            dt = min(dt, time.perf_counter() - t)
        eng.close()
        base = dt if base is None else base
        diff = np.abs(r.sky_lux[sub] - ref.sky_lux)[ok]
        rel = diff / ref.sky_lux[ok]
        print(f"  {label:8s} {dt:6.2f} s ({base / dt:.2f}x LOD off) | from the converged reference: mean"
              f" {rel.mean() * 100:.2f} %, energy {diff.sum() / ref.sky_lux[ok].sum() * 100:.2f} %,"
              f" {np.mean(rel > 0.2) * 100:.2f} % of points over 20 % | {r.elements_used.mean():.0f} elements/point")
        rows.append({"sample": name, "points": len(p), "colouring": label, "seconds": dt, "speedup": base / dt,
                     "ref_rel_err_mean": float(rel.mean()), "ref_energy_err": float(diff.sum() / ref.sky_lux[ok].sum()),
                     "share_over_20pc": float(np.mean(rel > 0.2)), "elements": float(r.elements_used.mean())})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default="boxes,townscape")
    ap.add_argument("--reference-points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=1, help="time each colouring this many times, keep the best")
    args = ap.parse_args()
    info = machine(gl=False)
    rows = []
    for name in args.samples.split(","):
        if name == "boxes":
            from skypoint.samples.boxes import boxes_sample
            sample = boxes_sample(300_000)
        else:
            from skypoint.samples.townscape import townscape_sample
            sample = townscape_sample()
        rows += study(name, sample, args.reference_points, args.repeat)
    write_result("lod-pooled", {"reference_points": args.reference_points, "repeat": args.repeat, "rows": rows},
                 machine_info=info)


if __name__ == "__main__":
    main()
