"""Sky + sun illuminance on the boxes sample, per visibility backend.

    python bench/illuminance.py [--triangles 300000] [--stride 3] [--backends raycast,gpu] [--limit N]

Points: every `stride`-th pixel of the 30 frames of the sample's path, cast
with Embree (stride 3: about the paper's point count), with LOD inputs as the
database would store them (1-pixel footprints). Measures, per backend,
seconds with LOD off and on, points x elements per second, the LOD speed-up
and error (mean |dE|/E against LOD off, and the mean 8-bit difference of a
white surface under the one exposure rule), and the GPU's shadow-map texel
sizes; the pooled residual (raycast, --pooled sparsities: its time, speed-up
and error against LOD off); the two ray engines (Embree packets, open3d) on
the same rays; a mu sweep of the sampled residual (lod_sweep); LOD off, the
default LOD and the sampled residual against a converged reference (16 rays
per element: LOD off's own sampling noise is the floor any LOD error against
LOD off sits on); the agreement of the raycast and gpu backends; the peak
RSS of a scaled run (--rss-points). Ratios are measured in the same run; each
time is the best of --repeat runs. Writes bench/results/illuminance.json.

--heldout BOXES,POINTS (--heldout-only: nothing else) measures each backend
against Radiance on a held-out scene of random boxes (bench/_heldout.py):
median / p95 error of the sky by cause for an overcast and a clear sky, the
sun's lit/shadow disagreement, and the time; it writes
bench/results/heldout.json.
"""
from __future__ import annotations

import argparse
import os
import time
import tomllib

import numpy as np

from _common import best_time, machine, peak_rss_mb, write_result
from skypoint.backends import IlluminanceEngine
from skypoint.light.lod import exposure_white
from skypoint.light.viewpoints import points_from_path
from skypoint.points.tonemap import auto_exposure, linear_to_srgb, tone_map
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky


def eight_bit(lux: np.ndarray, k: float) -> np.ndarray:
    """8-bit sRGB of a white Lambertian surface under `lux` (luminance lux/pi)."""
    return np.round(linear_to_srgb(tone_map((lux / np.pi)[:, None], k))[:, 0] * 255.0)


def lod_sweep(engine: IlluminanceEngine, points: np.ndarray, normals: np.ndarray, lod, fractions,
              white: float, exposure: float, repeat: int = 1, reference=None) -> list[dict]:
    """LOD speed-up against error for mu = fraction * white, one row per fraction.

    engine: a built IlluminanceEngine (its mu is changed and restored); points,
    normals (N, 3); lod: LodInputs; white: the exposure white (lux); exposure:
    tone_map's k. reference: (seconds, Illuminance) of LOD off, measured here if
    None. Rows: fraction, mu (lux px), seconds, speedup, elements (mean j_p),
    rel_error_mean, rel_error_p99 (|dE|/E of sky lux), d8_mean, d8_max (8-bit
    white-surface difference, sky + sun).
    """
    if reference is None:
        reference = best_time(lambda: engine.evaluate(points, normals), repeat)
    t_off, off = reference
    keep, rows = engine.mu, []
    try:
        for f in fractions:
            engine.mu = f * white
            t_on, on = best_time(lambda: engine.evaluate(points, normals, lod), repeat)
            rel = np.abs(on.sky_lux - off.sky_lux) / np.maximum(off.sky_lux, 1e-9)
            d8 = np.abs(eight_bit(on.sky_lux + on.sun_lux, exposure) - eight_bit(off.sky_lux + off.sun_lux, exposure))
            rows.append(dict(fraction=f, mu=engine.mu, seconds=t_on, speedup=t_off / t_on,
                             elements=float(on.elements_used.mean()), rel_error_mean=float(rel.mean()),
                             rel_error_p99=float(np.percentile(rel, 99)), d8_mean=float(d8.mean()),
                             d8_max=float(d8.max())))
    finally:
        engine.mu = keep
    return rows


def pooled_rows(scene, el, sun, pts, nrm, lod, sparsities, reference, exposure: float,
                repeat: int, rows: list | None = None) -> dict:
    """Time the pooled LOD residual at each sparsity on every point (its
    windows need the neighbours) against LOD off's (seconds, Illuminance)
    measured in the same run; print a row each (appended to `rows` as a
    dict) and return {sparsity: Illuminance}."""
    from skypoint.light.result import LodInputs

    t_off, off = reference
    out = {}
    for sp in sparsities:
        eng = IlluminanceEngine(scene, el, sun, backend="raycast", residual="pooled", pool_sparsity=sp)
        warm = slice(0, 2000)
        eng.evaluate(pts[warm], nrm[warm], LodInputs(lod.distance[warm], lod.footprint[warm], lod.cos_view[warm]))
        t, r = best_time(lambda: eng.evaluate(pts, nrm, lod), repeat)
        eng.close()
        rel = np.abs(r.sky_lux - off.sky_lux) / np.maximum(off.sky_lux, 1e-9)
        d8 = np.abs(eight_bit(r.sky_lux + r.sun_lux, exposure) - eight_bit(off.sky_lux + off.sun_lux, exposure))
        print(f"[raycast, pooled residual x{sp:g}] LOD on {t:.2f} s ({r.elements_used.mean():.0f} elements/point"
              f" kept) | speed-up {t_off / t:.2f}x | LOD error mean {rel.mean() * 100:.3f} %"
              f" (p99 {np.percentile(rel, 99) * 100:.1f} %), 8-bit white-surface diff mean {d8.mean():.3f}"
              f" (max {d8.max():.0f}) | load {os.getloadavg()[0]:.1f}")
        if rows is not None:
            rows.append({"sparsity": sp, "seconds": t, "speedup": t_off / t,
                         "elements": float(r.elements_used.mean()), "rel_error_mean": float(rel.mean()),
                         "rel_error_p99": float(np.percentile(rel, 99)), "d8_mean": float(d8.mean()),
                         "d8_max": float(d8.max())})
        out[sp] = r
    return out


def ray_engines(scene, el, sun, points, normals, repeat: int) -> dict:
    """Rays per second of the two ray engines on the same sky rays (the first
    chunk's, as the engine casts them) and whether they agree, ray for ray:
    {rays, points, embree_mrays_s, open3d_mrays_s, ratio, agree} ({} without embreex)."""
    from skypoint.light.embree import find_library
    from skypoint.light.rays import ray_caster

    if find_library() is None:
        print("ray engines: embreex is not installed, only open3d")
        return {}
    eng = IlluminanceEngine(scene, el, sun, backend="raycast")
    vb = eng.visibility
    n = min(len(points), vb.chunk)
    idx = vb.order(points[:n])
    nf = normals[idx].astype(np.float32)
    et = np.maximum(vb.vectors @ nf.T, 0.0)
    from skypoint.light.ray_kernels import count_pairs, element_rays
    from skypoint.light.raycast import offset_origins
    from skypoint.light.sampling import point_hash

    cls = (point_hash(points[idx]) % np.uint32(vb.strata)).astype(np.int64)
    offsets = count_pairs(et)
    rays = np.empty((int(offsets[-1]), 6), np.float32)
    element_rays(et, offsets, vb.geometries(offset_origins(points[idx], nf), nf, cls)[0], rays)
    hits, speed = {}, {}
    for name in ("embree", "open3d"):
        rv = ray_caster(scene, engine=name)
        rv.occluded(rays[:1000])                      # build the BVH, compile
        t, hits[name] = best_time(lambda: rv.occluded(rays), repeat)
        speed[name] = len(rays) / t / 1e6
    print(f"ray engines on {len(rays)} sky rays of {n} points: embree packets {speed['embree']:.1f} M rays/s,"
          f" open3d {speed['open3d']:.1f} M rays/s, ratio {speed['embree'] / speed['open3d']:.2f};"
          f" {np.mean(hits['embree'] == hits['open3d']) * 100:.4f} % of rays agree | load {os.getloadavg()[0]:.1f}")
    return {"rays": len(rays), "points": n, "embree_mrays_s": speed["embree"], "open3d_mrays_s": speed["open3d"],
            "ratio": speed["embree"] / speed["open3d"], "agree": float(np.mean(hits["embree"] == hits["open3d"]))}


#: Backend configurations of the held-out check: the two backends as
#: `auto` runs them, the ray caster converged, and the shadow maps with the
#: regions of before the footprint fit (one coarse map for sparse points) and
#: with one direction per element, each isolating one cause.
HELDOUT_CONFIGS = {
    "raycast": {"backend": "raycast"},
    "raycast, 16 rays per element": {"backend": "raycast", "samples": 16},
    "gpu": {"backend": "gpu"},
    "gpu, one direction per element": {"backend": "gpu", "maps_per_element": 1},
    "gpu, coarse regions, one direction (before)": {"backend": "gpu", "maps_per_element": 1, "max_size": 64.0,
                                                    "min_points": 2048, "texel_target": 1e-9},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=300_000)
    ap.add_argument("--stride", type=int, default=3)
    ap.add_argument("--elements", type=int, default=471)
    ap.add_argument("--backends", default="raycast,gpu")
    ap.add_argument("--limit", type=int, default=0, help="use only the first N points (0: all)")
    ap.add_argument("--repeat", type=int, default=1, help="best of this many runs per time")
    ap.add_argument("--sweep", default="1/16,1/4,1,4,1e6",
                    help="mu fractions of the exposure white for the raycast sweep ('' to skip)")
    ap.add_argument("--sweep-step", type=int, default=4, help="sweep on every k-th point")
    ap.add_argument("--reference-points", type=int, default=20_000,
                    help="compare LOD off and on with a converged 16-ray-per-element reference on this many points"
                         " (0 to skip)")
    ap.add_argument("--pooled", default="1,2,3",
                    help="pool sparsities to time the pooled LOD residual at (raycast; '' to skip)")
    ap.add_argument("--rss-points", type=int, default=0,
                    help="also colour this many points (tiled copies) through compute_illuminance and print peak RSS")
    ap.add_argument("--heldout", default="600,2000",
                    help="BOXES,POINTS of the held-out Radiance check ('' to skip)")
    ap.add_argument("--heldout-only", action="store_true", help="run only the held-out Radiance check")
    ap.add_argument("--radiance-ad", type=int, default=8192, help="Radiance's hemisphere rays per point (-ad)")
    args = ap.parse_args()
    info = machine()
    if args.heldout:
        from _heldout import run_heldout

        n_boxes, n_points = (int(v) for v in args.heldout.split(","))
        write_result("heldout", run_heldout(n_boxes, n_points, HELDOUT_CONFIGS, args.radiance_ad),
                     machine_info=info)
        if args.heldout_only:
            return

    s = boxes_sample(args.triangles)
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    el = split_sky(sky, elements=args.elements)
    t = time.perf_counter()
    vp = points_from_path(s.scene, s.path, stride=args.stride)
    pts, nrm, lod = vp.points, vp.normals, vp.lod
    if args.limit:
        from skypoint.light.result import LodInputs
        pts, nrm = pts[:args.limit], nrm[:args.limit]
        lod = LodInputs(lod.distance[:args.limit], lod.footprint[:args.limit], lod.cos_view[:args.limit])
    print(f"scene: {s.scene.n_triangles} triangles, {len(el)} elements, {len(pts)} points "
          f"({time.perf_counter() - t:.1f} s to cast them)")
    k = auto_exposure(sky.horizontal_illuminance, sky.sun.direct_normal_illuminance, sky.sun.altitude_deg)
    figures: dict = {"workload": {"triangles": s.scene.n_triangles, "elements": len(el), "points": len(pts),
                                  "stride": args.stride, "limit": args.limit, "repeat": args.repeat},
                     "backends": {}}
    results, pooled = {}, {}
    for backend in args.backends.split(","):
        t = time.perf_counter()
        eng = IlluminanceEngine(s.scene, el, sky.sun, backend=backend)
        setup = time.perf_counter() - t
        t = time.perf_counter()
        t_off, off = best_time(lambda: eng.evaluate(pts, nrm), args.repeat)
        t_on, on = best_time(lambda: eng.evaluate(pts, nrm, lod), args.repeat)
        pairs_off = float(off.elements_used.sum())
        rel = np.abs(on.sky_lux - off.sky_lux) / np.maximum(off.sky_lux, 1e-9)
        d8 = np.abs(eight_bit(on.sky_lux + on.sun_lux, k) - eight_bit(off.sky_lux + off.sun_lux, k))
        print(f"[{backend}] setup {setup:.2f} s | LOD off {t_off:.2f} s ({pairs_off / t_off / 1e6:.2f} M point-elements/s,"
              f" {off.elements_used.mean():.0f} elements/point) | LOD on {t_on:.2f} s"
              f" ({on.elements_used.mean():.0f} elements/point) | speed-up {t_off / t_on:.2f}x |"
              f" LOD error mean {rel.mean() * 100:.3f} % (max {rel.max() * 100:.1f} %),"
              f" 8-bit white-surface diff mean {d8.mean():.3f} (max {d8.max():.0f}) | mu {eng.mu:.0f} lux px"
              f" ({eng.residual} residual) | load {os.getloadavg()[0]:.1f}")
        row = {"setup_s": setup, "lod_off_s": t_off, "lod_on_s": t_on, "speedup": t_off / t_on,
               "mpoint_elements_per_s": pairs_off / t_off / 1e6, "elements_off": float(off.elements_used.mean()),
               "elements_on": float(on.elements_used.mean()), "rel_error_mean": float(rel.mean()),
               "rel_error_max": float(rel.max()), "d8_mean": float(d8.mean()), "d8_max": float(d8.max()),
               "mu": float(eng.mu), "residual": eng.residual}
        if backend == "gpu":
            tex = np.asarray(eng.visibility.texel_sizes)
            print(f"[gpu] sky shadow-map texels: median {np.median(tex) * 100:.1f} cm,"
                  f" 90th percentile {np.percentile(tex, 90) * 100:.1f} cm over {len(tex)} maps")
            row.update({"texel_median_m": float(np.median(tex)), "texel_p90_m": float(np.percentile(tex, 90)),
                        "shadow_maps": len(tex)})
        figures["backends"][backend] = row
        eng.close()
        results[backend] = (t_off, off, on, eng.residual)
        if backend == "raycast" and args.pooled:
            figures["pooled"] = []
            pooled = pooled_rows(s.scene, el, sky.sun, pts, nrm, lod, [float(v) for v in args.pooled.split(",")],
                                 (t_off, off), k, args.repeat, figures["pooled"])
    white = exposure_white(el, sky.sun)
    if "raycast" in results:
        figures["ray_engines"] = ray_engines(s.scene, el, sky.sun, pts, nrm, max(args.repeat, 2))
    if args.sweep and "raycast" in results:
        from skypoint.light.result import LodInputs
        step = slice(None, None, args.sweep_step)
        sub = LodInputs(lod.distance[step], lod.footprint[step], lod.cos_view[step])
        # the sampled residual: the pooled one keeps 2 elements whatever mu, and
        # every k-th point is too sparse to pool
        eng = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast", residual="sampled")
        rows = lod_sweep(eng, pts[step], nrm[step], sub, [eval(f, {}) for f in args.sweep.split(",")],
                         white, k, args.repeat)
        print(f"mu sweep (raycast, sampled residual, every {args.sweep_step}th point, white {white:.0f} lux,"
              f" load {os.getloadavg()[0]:.1f}):")
        for r in rows:
            print(f"  mu = white x {r['fraction']:g} ({r['mu']:.0f} lux px): {r['seconds']:.2f} s,"
                  f" speed-up {r['speedup']:.2f}x, {r['elements']:.0f} elements/point, |dE|/E mean"
                  f" {r['rel_error_mean'] * 100:.3f} % (p99 {r['rel_error_p99'] * 100:.1f} %), 8-bit mean"
                  f" {r['d8_mean']:.3f} (max {r['d8_max']:.0f})")
        figures["mu_sweep"] = {"white_lux": float(white), "step": args.sweep_step, "rows": rows}
    if args.reference_points and "raycast" in results:
        # LOD off has its own sampling noise (one jittered ray per element):
        # both against a reference with 16 rays per element on a random subset
        sub = np.sort(np.random.default_rng(0).choice(len(pts), min(args.reference_points, len(pts)), replace=False))
        from skypoint.light.result import LodInputs
        sub_lod = LodInputs(lod.distance[sub], lod.footprint[sub], lod.cos_view[sub])
        ref = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast", samples=16).evaluate(pts[sub], nrm[sub])
        _, off, on, on_residual = results["raycast"]
        sampled = IlluminanceEngine(s.scene, el, sky.sun, backend="raycast", residual="sampled").evaluate(
            pts[sub], nrm[sub], sub_lod)
        err = lambda lux: np.mean(np.abs(lux - ref.sky_lux) / np.maximum(ref.sky_lux, 1e-9)) * 100
        # the pooled residual (the default) needs its neighbours: those points
        # come from the whole run; the sampled one is per point
        pooled_part = "".join(f", pooled x{sp:g} {err(r.sky_lux[sub]):.2f} %" for sp, r in pooled.items())
        print(f"against 16 rays per element ({len(sub)} points): LOD off {err(off.sky_lux[sub]):.2f} %, LOD on"
              f" (default mu, {on_residual} residual) {err(on.sky_lux[sub]):.2f} %, sampled residual"
              f" {err(sampled.sky_lux):.2f} %{pooled_part} mean |dE|/E of sky lux")
        figures["reference"] = {"points": len(sub), "lod_off": err(off.sky_lux[sub]) / 100,
                                "lod_on": err(on.sky_lux[sub]) / 100, "lod_on_residual": on_residual,
                                "sampled": err(sampled.sky_lux) / 100,
                                **{f"pooled_x{sp:g}": err(r.sky_lux[sub]) / 100 for sp, r in pooled.items()}}
    if args.rss_points:
        from skypoint.backends import compute_illuminance
        reps = -(-args.rss_points // len(pts))
        big_p = np.tile(pts, (reps, 1))[:args.rss_points]
        big_n = np.tile(nrm, (reps, 1))[:args.rss_points]
        before = peak_rss_mb()
        t = time.perf_counter()
        r = compute_illuminance(s.scene, el, sky.sun, big_p, big_n, None, backend="raycast")
        seconds = time.perf_counter() - t
        figures["rss"] = {"points": args.rss_points, "seconds": seconds, "peak_rss_mb": peak_rss_mb(),
                          "before_mb": before}
        print(f"{args.rss_points} points through compute_illuminance (LOD off): {seconds:.1f} s,"
              f" peak RSS {peak_rss_mb():.0f} MB"
              f" (before: {before:.0f} MB; inputs {big_p.nbytes * 2 / 2**20:.0f} MB, outputs"
              f" {(r.sky_rgb.nbytes + r.sky_lux.nbytes * 2 + r.elements_used.nbytes) / 2**20:.0f} MB)")
    if len(results) == 2:
        (ta, a, _, _), (tb, b, _, _) = results.values()     # LOD off of each backend
        rel = np.abs(a.sky_lux - b.sky_lux) / np.maximum(a.sky_lux, 1e-9)
        print(f"raycast/gpu time ratio (LOD off) {ta / tb:.2f}; sky median |d|/E {np.median(rel) * 100:.2f} %;"
              f" sun lit/shadowed agreement {np.mean((a.sun_lux > 0) == (b.sun_lux > 0)) * 100:.2f} %")
        names = list(results)
        figures["backend_agreement"] = {"backends": names, "time_ratio_lod_off": ta / tb,
                                        "sky_rel_diff_median": float(np.median(rel)),
                                        "sky_rel_diff_p95": float(np.percentile(rel, 95)),
                                        "sun_agreement": float(np.mean((a.sun_lux > 0) == (b.sun_lux > 0)))}
    figures["load_average_after"] = os.getloadavg()[0]
    write_result("illuminance", figures, machine_info=info)


if __name__ == "__main__":
    main()
