"""Sunlight hours for one day: seconds per million points of the sampled
count (`skypoint sunhours`: grid rays bisected where two disagree) against a
plain ray every minute in the same run, and the sampled count's error
against the plain one (minutes per point).

Workloads: the townscape sample and, where present, Den Haag's buildings and
terrain (shared/data/cities; RD New gives the place). Points are spread
over the whole surface but the downward faces (skypoint.testing.surface_points)
in Morton order, as a database keeps them near each other. The plain count runs on a random
subset (it casts a ray a minute); its seconds per million points come from
that subset. Writes bench/results/sunhours.json.

Run: python bench/sunhours.py [--points 1000000] [--subset 40000]
"""
from __future__ import annotations

import argparse
import datetime as dt
import os
import time

import numpy as np

from _common import best_time, cities_dir, denhaag_files, machine, write_result
from skypoint import defaults
from skypoint.geometry.morton import morton_order
from skypoint.light.rays import ray_caster
from skypoint.light.sunhours import grid_samples_for, plain_sunlight_hours, sun_path, sunlight_hours
from skypoint.sky.clock import local_window, parse_zone, zone_at
from skypoint.testing.surface_points import surface_points

DATES = (dt.date(2026, 3, 21), dt.date(2026, 6, 21))
GRIDS_MIN = (8, 16, 32, 64)


def workloads():
    from skypoint.samples.townscape import townscape_sample

    yield "townscape", townscape_sample(0).scene, (52.08, 4.31, 0.0)
    if (cities_dir() / "denhaag").is_dir():
        from skypoint.scene import load_scene
        from skypoint.sky.place import origin_place

        scene = load_scene(list(denhaag_files()))
        # the OBJ's local origin in RD New (cities/denhaag/denhaag.json: world = local + offset)
        yield "denhaag", scene, origin_place((78682.0, 457939.0), "EPSG:28992")


def errors_min(sampled: np.ndarray, plain: np.ndarray) -> dict:
    d = np.abs(sampled - plain) * 60.0
    return {"median_abs_min": float(np.median(d)), "mean_abs_min": float(d.mean()),
            "p95_abs_min": float(np.percentile(d, 95)), "p99_abs_min": float(np.percentile(d, 99)),
            "max_abs_min": float(d.max()), "share_over_5_min": float((d > 5).mean())}


def cpu_seconds(fn):
    c = time.process_time()
    out = fn()
    return time.process_time() - c, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--subset", type=int, default=40_000)
    args = ap.parse_args()
    info = machine(gl=False)
    threads = os.cpu_count()
    results = {"points": args.points, "subset": args.subset, "step_min": defaults.SUNHOURS.step_minutes,
               "grid_min": defaults.SUNHOURS.grid_minutes, "workloads": []}
    for name, scene, (lat, lon, gamma) in workloads():
        zone = zone_at(lat, lon) if name == "denhaag" else parse_zone("+01:00")
        rays = ray_caster(scene)
        # downward faces (the buildings' floor polygons) are never seen from a path: not in a database
        pos, nrm = surface_points(scene, int(args.points * 1.3), seed=1)
        up_ish = np.flatnonzero(nrm[:, 2] > -0.5)[:args.points]
        pos, nrm = pos[up_ish], nrm[up_ish]
        order = morton_order(pos, quantise="divide")
        pos, nrm = pos[order], nrm[order]
        subset = np.sort(np.random.default_rng(2).choice(args.points, args.subset, replace=False))
        sunlight_hours(rays, pos[:2000], nrm[:2000], sun_path(*local_window(DATES[0], zone),
                                                                dt.timedelta(minutes=1), lat, lon, gamma))  # compile
        for date in DATES:
            path = sun_path(*local_window(date, zone), dt.timedelta(minutes=defaults.SUNHOURS.step_minutes),
                            lat, lon, gamma)
            seconds, (hours, stats) = best_time(lambda: sunlight_hours(rays, pos, nrm, path), repeat=2)
            cpu, _ = cpu_seconds(lambda: sunlight_hours(rays, pos, nrm, path))
            plain_s, plain = best_time(lambda: plain_sunlight_hours(rays, pos[subset], nrm[subset], path))
            row = {"workload": name, "triangles": scene.n_triangles, "date": date.isoformat(),
                   "latitude": lat, "longitude": lon, "sun_hours": path.day_hours,
                   "sampled_s_per_mpt": seconds / args.points * 1e6, "sampled_cpu_s_per_mpt": cpu / args.points * 1e6,
                   "rays_per_point": stats.rays_per_point,
                   "plain_s_per_mpt": plain_s / args.subset * 1e6,
                   "sun_samples": int(np.count_nonzero(path.up)),
                   "speedup": (plain_s / args.subset) / (seconds / args.points),
                   "mean_hours": float(hours.mean()), **errors_min(hours[subset], plain)}
            sweep = []
            for grid in GRIDS_MIN:
                coarse = grid_samples_for(defaults.SUNHOURS.step_minutes, grid)
                s, (h, st) = best_time(lambda: sunlight_hours(rays, pos[subset], nrm[subset], path, coarse=coarse))
                sweep.append({"grid_min": grid, "s_per_mpt": s / args.subset * 1e6,
                              "rays_per_point": st.rays_per_point, **errors_min(h, plain)})
            row["grid_sweep"] = sweep
            results["workloads"].append(row)
            print(f"{name} {date}: sampled {row['sampled_s_per_mpt']:.2f} s/Mpt (cpu {row['sampled_cpu_s_per_mpt']:.2f}, "
                  f"{row['rays_per_point']:.1f} rays/pt), plain {row['plain_s_per_mpt']:.1f} s/Mpt, "
                  f"{row['speedup']:.0f}x; |diff| median {row['median_abs_min']:.2f} mean {row['mean_abs_min']:.2f} "
                  f"p95 {row['p95_abs_min']:.1f} max {row['max_abs_min']:.0f} min")
            for s in sweep:
                print(f"   grid {s['grid_min']:>3} min: {s['rays_per_point']:.1f} rays/pt, {s['s_per_mpt']:.2f} s/Mpt, "
                      f"mean {s['mean_abs_min']:.2f} p95 {s['p95_abs_min']:.1f} max {s['max_abs_min']:.0f} min")
    results["threads"] = threads
    write_result("sunhours", results, machine_info=info)


if __name__ == "__main__":
    main()
