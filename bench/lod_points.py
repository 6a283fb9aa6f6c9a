"""Where database LOD pays: the engine on the paper workload's own points,
LOD on vs off, for the points of the first frames (the whole city seen from
afar: small screen weights) and for a random sample of all points: seconds
LOD off and on, the speed-up, elements per point and the mean |dE|/E of sky
+ sun. Writes bench/results/lod-points.json.

Run: python bench/lod_points.py [--points 100000] [--mu X]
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
from skypoint.light.lod import screen_weight
from skypoint.light.result import LodInputs
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--mu", type=float, default=None, help="LOD bound (default: the engine's)")
    args = ap.parse_args()
    info = machine()
    sample = boxes_sample()
    sky = sky_from_dict(tomllib.loads(sample.sky_toml))
    elements = split_sky(sky, elements=471)
    with tempfile.TemporaryDirectory() as tmp:
        db_path = Path(tmp) / "boxes.db"
        preprocess(sample.scene, sample.path, db_path)  # acquisition only
        with open_database(db_path) as db:
            cols = db.read(["position", "normal", "nearest_distance", "footprint", "cos_view"])
    omega = sample.path.centre_pixel_solid_angle
    engine = IlluminanceEngine(sample.scene, elements, sky.sun, "raycast", mu=args.mu, pixel_solid_angle=omega)
    n_all = len(cols["position"])
    rng = np.random.default_rng(0)
    sets = {"first frames": np.arange(min(args.points, n_all)),
            "random sample": np.sort(rng.choice(n_all, min(args.points, n_all), replace=False))}
    print(f"{n_all:,} points, mu {engine.mu:.0f} lux x px, load average {os.getloadavg()[0]:.1f}")
    figures = {"points_total": n_all, "points": args.points, "mu": float(engine.mu), "sets": []}
    print(f"{'points':14s} {'median px':>9s} {'full s':>7s} {'LOD s':>7s} {'speed-up':>8s} {'elements':>15s} {'mean |dE|/E':>11s}")
    for name, idx in sets.items():
        p = cols["position"][idx].astype(np.float64)
        n = cols["normal"][idx].astype(np.float64)
        lod = LodInputs(*(cols[k][idx].astype(np.float64) for k in ("nearest_distance", "footprint", "cos_view")))
        t = time.perf_counter()
        full = engine.evaluate(p, n, None)
        t_full = time.perf_counter() - t
        t = time.perf_counter()
        part = engine.evaluate(p, n, lod)
        t_lod = time.perf_counter() - t
        e_full, e_lod = full.sky_lux + full.sun_lux, part.sky_lux + part.sun_lux
        ok = e_full > 1.0
        err = float(np.mean(np.abs(e_lod - e_full)[ok] / e_full[ok]))
        px = float(np.median(screen_weight(lod, 1.0 / omega)))
        print(f"{name:14s} {px:9.1f} {t_full:7.2f} {t_lod:7.2f} {t_full / t_lod:8.2f} "
              f"{full.elements_used.mean():6.0f} -> {part.elements_used.mean():5.0f} {err:11.2%}")
        figures["sets"].append({"set": name, "median_px": px, "full_s": t_full, "lod_s": t_lod,
                                "speedup": t_full / t_lod, "elements_full": float(full.elements_used.mean()),
                                "elements_lod": float(part.elements_used.mean()), "mean_rel_err": err})
    engine.close()
    write_result("lod-points", figures, machine_info=info)


if __name__ == "__main__":
    main()
