"""Interreflection: the colouring's time per bounce count against direct-only
in the same run, and the light against Radiance with the same albedos.

    python bench/bounce.py [--bounces 0,1,2] [--points 300] [--rays 64,256] [--repeat 2] [--skip-radiance]

Time: the townscape sample's database (acquired once, no sky), a copy
coloured per bounce count, --repeat times interleaved (the best kept); seconds and seconds per million points, and the ratio to the
direct colouring (bounces 0) of the same run; the patch sides the cache lit;
the per-point gathers of sensor points (illuminance) per million points.
Accuracy: sky_lux + sun_lux + indirect_lux (the direct part converged) against
Radiance (radiance.rtrace_bounces, every surface grey at its own albedo's
luminance) at --points points each of the townscape (seen from its path),
the street canyon sample and a cut of Den Haag (walls, ground and roofs
within 120 m of its centre), per gather-ray count and for the two ways a
point takes its light (its patch's gather, its own gather). Writes
bench/results/bounce.json.
"""
from __future__ import annotations

import argparse
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from _common import REPO, machine, write_result
from skypoint import defaults


def colouring_times(bounce_counts: list[int], sensor_points: int, repeat: int) -> dict:
    import shutil

    from skypoint.db import open_database
    from skypoint.light.bounce import Interreflection
    from skypoint.preprocess import preprocess
    from skypoint.preprocess.colour import colour_database
    from skypoint.samples.townscape import townscape_sample
    from skypoint.sky import sky_from_dict

    s = townscape_sample()
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        db_path = Path(tmp) / "town.db"
        preprocess(s.scene, s.path, db_path)                       # acquisition only
        best = {b: float("inf") for b in bounce_counts}
        for _ in range(repeat):                 # the counts interleaved, so a busy spell hits them alike
            for b in bounce_counts:
                copy = Path(tmp) / f"copy{b}.db"
                shutil.copy(db_path, copy)
                with open_database(copy, "w") as db:
                    n = db.n_points
                    t0 = time.perf_counter()
                    colour_database(db, s.scene, sky, s.sky_toml, bounces=b)
                    best[b] = min(best[b], time.perf_counter() - t0)
                copy.unlink()
        for b in bounce_counts:
            rows.append({"bounces": b, "seconds": best[b], "s_per_mpoint": best[b] / n * 1e6})
            print(f"colour, {b} bounces: {best[b]:.1f} s ({best[b] / n * 1e6:.1f} s per million points; best of "
                  f"{repeat})", flush=True)
        with open_database(db_path) as db:
            pos = db.read(["position", "normal"])
    direct = next(r["seconds"] for r in rows if r["bounces"] == 0)
    for r in rows:
        r["vs_direct"] = r["seconds"] / direct
    # sensor points (illuminance): each gathers its own rays
    pick = np.random.default_rng(0).choice(len(pos["position"]), min(sensor_points, len(pos["position"])),
                                           replace=False)
    bounce = Interreflection(s.scene, sky, 1)
    t0 = time.perf_counter()
    bounce.indirect(pos["position"][pick].astype(np.float64), pos["normal"][pick].astype(np.float64))
    gather_s = time.perf_counter() - t0
    lit = bounce.patches_lit
    bounce.close()
    print(f"per-point gathers (sensors), 1 bounce: {gather_s / len(pick) * 1e6:.1f} s per million points "
          f"(the cache's patches included)")
    return {"points": n, "rows": rows, "sensor_points": len(pick), "sensor_gather_s_per_mpoint":
            gather_s / len(pick) * 1e6, "sensor_patch_sides_lit": lit}


def accuracy(n_points: int, rays: list[int], bounces: int) -> list[dict]:
    from skypoint.samples.townscape import townscape_sample
    from skypoint.scene import load_scene
    from skypoint.sky import load_sky, sky_from_dict
    from skypoint.testing.bounce_reference import city_points, compare_with_radiance, grey, path_points

    clear = load_sky(str(REPO / "samples" / "skies" / "clear_sun.toml"))
    town = townscape_sample()
    cases = [("townscape", lambda: grey(town.scene), sky_from_dict(tomllib.loads(town.sky_toml)),
              lambda sc: path_points(sc, town.path, n_points)),
             ("canyon", lambda: grey(load_scene([str(REPO / "samples" / "canyon" / "scene.obj")])), clear,
              lambda sc: city_points(sc, n_points, half_width=1e9)),
             ("denhaag", lambda: grey(load_scene([f"/work/shared/data/cities/denhaag/denhaag{x}.obj"
                                                  for x in ("", "_terrain")])), clear,
              lambda sc: city_points(sc, n_points))]
    out = []
    for name, make, sky, points in cases:
        scene = make()
        p, n, t = points(scene)
        radiance = None
        with tempfile.TemporaryDirectory() as tmp:
            for r in rays:
                for how, tri in (("patch", t), ("point", None)):
                    res = compare_with_radiance(scene, sky, p, n, bounces, tmp, triangles=tri, radiance=radiance,
                                                gather_rays=r)
                    radiance = res.pop("arrays")["radiance"]
                    res.update(scene=name, gather_rays=r, method=how)
                    out.append(res)
                    print(f"{name}, {bounces} bounce(s), {r} rays, {how} gathers: median |dE|/E "
                          f"{res['median']:.2%}, p95 {res['p95']:.2%}, mean {res['mean']:+.2%} "
                          f"(direct only: median {res['direct_median']:.1%}, p95 {res['direct_p95']:.1%}; "
                          f"{res['points']} points)", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bounces", default="0,1,2", help="bounce counts to time (0 first: the baseline)")
    ap.add_argument("--points", type=int, default=300, help="points per scene against Radiance")
    ap.add_argument("--rays", default=f"64,{defaults.BOUNCE.gather_rays}", help="gather-ray counts to compare")
    ap.add_argument("--sensor-points", type=int, default=100_000, help="sensor points for the per-point gathers")
    ap.add_argument("--repeat", type=int, default=2, help="colourings per bounce count (the best is kept)")
    ap.add_argument("--skip-radiance", action="store_true")
    args = ap.parse_args()
    info = machine()
    counts = [int(x) for x in args.bounces.split(",")]
    results = {"timing": colouring_times(counts, args.sensor_points, args.repeat), "defaults": {
        "gather_rays": defaults.BOUNCE.gather_rays, "patch_rays": defaults.BOUNCE.patch_rays,
        "patch_spacing_m": defaults.BOUNCE.patch_spacing_m, "patch_elements": defaults.BOUNCE.patch_elements}}
    if not args.skip_radiance:
        results["radiance"] = accuracy(args.points, [int(x) for x in args.rays.split(",")], 1)
    write_result("bounce", results, machine_info=info)


if __name__ == "__main__":
    main()
