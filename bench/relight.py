"""Relighting from the stored sky basis against direct colourings, on the
boxes and the townscape samples (short paths at a low resolution, so the
bench runs in a few minutes on two cores).

Per sample: acquire the points (preprocess without a sky), store their sky
visibility (`skypoint visibility`: seconds, bytes per point in the column and
on disk), then for CIE types 1, 5, 9, 12 and 15 under three sun positions
relight the whole database (relight_database: seconds per million points,
split into read, sun rays, kernel and write) and compare, on a random subset
of points, with the direct light without LOD (471 elements x 8 jittered rays
each): mean |dE|/E (mean |dE| over mean E of the sky light), p95 of the
per-point |dE|/E (E above 1 % of the horizontal illuminance), bias, and the
share of points lit by the sun in one and shadowed in the other. Recolouring
(a direct colouring of the whole database with preprocess's defaults) is
timed under one sky in the same run, and its error against the same
reference printed beside the relit one (equal error). The relight kernel
alone is timed on a million points. A sweep over cell counts and bits on
the townscape's subset is what chose the default basis (docs/relight.md#cells).

    python bench/relight.py [--points N] [--frames F] [--resolution W H] [--no-sweep]

Writes bench/results/relight.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import machine, peak_rss_mb, write_result

TYPES = (1, 5, 9, 12, 15)
#: (altitude, azimuth) in degrees: a low morning sun, a mid-day one, a high one.
SUNS = ((15.0, 100.0), (40.0, 160.0), (65.0, 220.0))
#: (cells, bits, rays per cell) of the sweep that chose the default basis.
SWEEP = ((288, 2, 3), (576, 1, 1), (576, 2, 3), (576, 2, 15), (768, 2, 3), (1024, 1, 1), (1024, 2, 3), (576, 4, 15))
HORIZONTAL_LUX, DNI_LUX = 12000.0, 60000.0


def _sky(sky_type: int, altitude: float, azimuth: float):
    from skypoint.sky import make_sky
    from skypoint.sky.model import make_sun

    return make_sky(sky_type, horizontal_illuminance=HORIZONTAL_LUX, sun=make_sun(altitude, azimuth, DNI_LUX))


def _sky_toml(sky_type: int, altitude: float, azimuth: float) -> str:
    return (f"[sky]\ntype = {sky_type}\nhorizontal_illuminance = {HORIZONTAL_LUX}\n\n[sun]\naltitude = {altitude}\n"
            f"azimuth = {azimuth}\ndirect_normal_illuminance = {DNI_LUX}\n")


def _sample(name: str, frames: int, resolution: tuple[int, int]):
    from skypoint.samples.boxes import boxes_sample
    from skypoint.samples.townscape import townscape_sample

    s = boxes_sample(60_000, seed=0) if name == "boxes" else townscape_sample(0)
    step = max(1, s.path.n_frames // frames)
    p = dataclasses.replace(s.path, eyes=s.path.eyes[::step][:frames], targets=s.path.targets[::step][:frames],
                            resolution=tuple(resolution))
    return dataclasses.replace(s, path=p)


def run_sample(name: str, folder: Path, frames: int, resolution, n_ref: int, n_truth: int) -> dict:
    from skypoint.db import open_database
    from skypoint.light.rays import ray_caster
    from skypoint.light.sky_basis import COLUMN
    from skypoint.preprocess import preprocess
    from skypoint.preprocess.colour import colour_database
    from skypoint.preprocess.relight import relight_database
    from skypoint.preprocess.visibility import compute_visibility
    from skypoint.testing.relight_compare import converged_rays, direct_light, errors, lit_disagreement

    s = _sample(name, frames, resolution)
    db_path = folder / f"{name}.db"
    t0 = time.perf_counter()
    preprocess(s.scene, s.path, db_path)
    acquire_s = time.perf_counter() - t0
    out: dict = {"acquire_s": acquire_s}
    with open_database(db_path, "w") as db:
        n = db.n_points
        t0 = time.perf_counter()
        vr = compute_visibility(db, s.scene)
        out["visibility_s"] = time.perf_counter() - t0
        stored = db._q("SELECT SUM(LENGTH(data)) FROM chunk_columns WHERE name = ?", (COLUMN,))[0][0]
        out.update(points=n, cells=vr.cells, bits=vr.bits, bytes_per_point=vr.bytes_per_point,
                   stored_bytes_per_point=stored / n, visibility_us_per_point=out["visibility_s"] / n * 1e6)
        print(f"{name}: {n} points acquired in {acquire_s:.1f} s; visibility {out['visibility_s']:.1f} s "
              f"({vr.cells} cells x {vr.bits} bits = {vr.bytes_per_point} B a point, {stored / n:.1f} B on disk)",
              flush=True)
        cols = db.read(["position", "normal"])
        rng = np.random.default_rng(7)
        idx = np.sort(rng.choice(n, min(n_ref, n), replace=False))
        pts, nrm = cols["position"][idx].astype(np.float64), cols["normal"][idx].astype(np.float64)
        rays = ray_caster(s.scene)
        tidx = idx[:n_truth]
        converged = converged_rays(s.scene, pts[:n_truth], nrm[:n_truth], rays=rays)
        rows = []
        for t in TYPES:
            for alt, az in SUNS:
                sky = _sky(t, alt, az)
                t0 = time.perf_counter()
                ref = direct_light(s.scene, sky, pts, nrm, elements=471, samples=8)
                ref_s = time.perf_counter() - t0
                rep = relight_database(db, sky, _sky_toml(t, alt, az), scene=s.scene, rays=rays,
                                       bounces=0)  # the direct light only: bench/relight_bounce.py times the bounce
                got = db.read(["sky_lux", "sun_lux"])
                e = errors(got["sky_lux"][idx], ref.sky_lux, 0.01 * sky.horizontal_illuminance)
                tot = errors(got["sky_lux"][idx] + got["sun_lux"][idx], ref.sky_lux + ref.sun_lux,
                             0.01 * sky.horizontal_illuminance)
                truth = converged.sky_lux(sky)
                vs_truth = errors(got["sky_lux"][tidx], truth, 0.01 * sky.horizontal_illuminance)
                direct_vs_truth = errors(ref.sky_lux[:n_truth], truth, 0.01 * sky.horizontal_illuminance)
                relit_s = sum(rep.seconds.values())
                row = {"type": t, "sun_altitude": alt, "sun_azimuth": az, **e, "total_mean_rel": tot["mean_rel"],
                       "lit_disagreement": lit_disagreement(got["sun_lux"][idx], ref.sun_lux),
                       "relight_s_per_mpt": relit_s / n * 1e6,
                       **{f"{k}_s_per_mpt": v / n * 1e6 for k, v in rep.seconds.items()},
                       "reference_s": ref_s, "truth_mean_rel": vs_truth["mean_rel"],
                       "truth_p95_rel": vs_truth["p95_rel"], "truth_bias_rel": vs_truth["bias_rel"],
                       "direct_truth_mean_rel": direct_vs_truth["mean_rel"],
                       "direct_truth_p95_rel": direct_vs_truth["p95_rel"],
                       "direct_truth_bias_rel": direct_vs_truth["bias_rel"]}
                rows.append(row)
                print(f"  type {t:2d} sun {alt:4.0f}/{az:3.0f}: mean |dE|/E {e['mean_rel'] * 100:5.2f} %  p95 "
                      f"{e['p95_rel'] * 100:5.2f} %  bias {e['bias_rel'] * 100:+.2f} %  sun lit/shadow disagreement "
                      f"{row['lit_disagreement'] * 100:.3f} %  | against converged rays: relit {vs_truth['mean_rel'] * 100:.2f} % "
                      f"(bias {vs_truth['bias_rel'] * 100:+.2f} %), direct {direct_vs_truth['mean_rel'] * 100:.2f} % "
                      f"(bias {direct_vs_truth['bias_rel'] * 100:+.2f} %) | relight {row['relight_s_per_mpt']:.2f} s/Mpt "
                      f"(kernel {row['kernel_s_per_mpt']:.3f}, sun rays {row['sun_s_per_mpt']:.3f})", flush=True)
        out["skies"] = rows
        # recolouring: a direct colouring of the whole database (preprocess's defaults), same run
        t, (alt, az) = 12, SUNS[1]
        sky = _sky(t, alt, az)
        t0 = time.perf_counter()
        rc = colour_database(db, s.scene, sky, _sky_toml(t, alt, az))
        colour_s = time.perf_counter() - t0
        got = db.read(["sky_lux"], colouring=rc.key)["sky_lux"]
        ref = direct_light(s.scene, sky, pts, nrm, elements=471, samples=8)
        e_direct = errors(got[idx], ref.sky_lux, 0.01 * sky.horizontal_illuminance)
        relit_row = next(r for r in rows if r["type"] == t and r["sun_altitude"] == alt)
        out["recolour"] = {"type": t, "sun_altitude": alt, "sun_azimuth": az, "s_per_mpt": colour_s / n * 1e6,
                           "elements": rc.elements, **e_direct,
                           "speedup": colour_s / n * 1e6 / relit_row["relight_s_per_mpt"]}
        print(f"  recolour (direct, LOD defaults, {rc.elements} elements): {colour_s / n * 1e6:.1f} s/Mpt, mean "
              f"|dE|/E {e_direct['mean_rel'] * 100:.2f} % against relight {relit_row['relight_s_per_mpt']:.2f} s/Mpt"
              f" at {relit_row['mean_rel'] * 100:.2f} %: {out['recolour']['speedup']:.0f}x", flush=True)
    return out


def kernel_time(vis: np.ndarray, normals: np.ndarray, points: int = 1_000_000) -> dict:
    """The relight kernel alone on `points` points: a sample's stored
    visibility and normals repeated (best of 5, after a warm-up; 2 threads and 1)."""
    from skypoint import defaults
    from skypoint.jit import numba
    from skypoint.light.relight_kernel import relight_points, sky_light
    from skypoint.light.sky_basis import sky_basis

    basis = sky_basis(defaults.RELIGHT.cells, defaults.RELIGHT.bits)
    reps = -(-points // len(vis))
    vis = np.tile(vis, (reps, 1))[:points]
    nrm = np.tile(normals, (reps, 1))[:points].astype(np.float32)
    alb = np.full((points, 3), 0.4, np.float32)
    lit = np.ones(points, np.uint8)
    t0 = time.perf_counter()
    light = sky_light(_sky(12, 40.0, 160.0), basis)
    prepare = time.perf_counter() - t0
    relight_points(vis[:1000], nrm[:1000], alb[:1000], light, lit[:1000])
    out = {"points": points, "sky_prepare_s": prepare}
    threads = numba.get_num_threads()
    for key, th in (("s_per_mpt", threads), ("s_per_mpt_1_thread", 1)):
        numba.set_num_threads(th)
        best = np.inf
        for _ in range(5):
            t0 = time.perf_counter()
            relight_points(vis, nrm, alb, light, lit)
            best = min(best, time.perf_counter() - t0)
        out[key] = best / points * 1e6
    numba.set_num_threads(threads)
    return out


def sweep(folder: Path, n_truth: int) -> list[dict]:
    """Relit error against converged rays by cells, bits and rays per cell, on
    townscape points under its brightest-cell-near-the-horizon skies (types 12
    and 15, a 15 degree sun) and an overcast one (type 1)."""
    from skypoint.db import open_database
    from skypoint.light.rays import ray_caster
    from skypoint.light.sky_basis import sky_basis
    from skypoint.testing.relight_compare import converged_rays, errors, relit_light, visibility_of

    scene = _sample("townscape", 1, (8, 8)).scene
    with open_database(folder / "townscape.db") as db:
        cols = db.read(["position", "normal"])
    idx = np.sort(np.random.default_rng(11).choice(len(cols["position"]), min(n_truth, len(cols["position"])),
                                                   replace=False))
    pts, nrm = cols["position"][idx].astype(np.float64), cols["normal"][idx].astype(np.float64)
    rays = ray_caster(scene)
    skies = {1: _sky(1, *SUNS[1]), 12: _sky(12, *SUNS[0]), 15: _sky(15, *SUNS[0])}
    converged = converged_rays(scene, pts, nrm, rays=rays)
    truth = {t: converged.sky_lux(sky) for t, sky in skies.items()}
    rows = []
    for cells, bits, per_cell in SWEEP:
        basis = sky_basis(cells, bits, per_cell)
        t0 = time.perf_counter()
        vis = visibility_of(scene, basis, pts, nrm, rays)
        vis_s = time.perf_counter() - t0
        row = {"cells": cells, "bits": bits, "rays": per_cell, "bytes_per_point": basis.bytes_per_point,
               "visibility_us_per_point": vis_s / len(pts) * 1e6}
        for t, sky in skies.items():
            e = errors(relit_light(scene, sky, basis, vis, pts, nrm, rays).sky_lux, truth[t],
                       0.01 * sky.horizontal_illuminance)
            row[f"type{t}_mean_rel"], row[f"type{t}_p95_rel"] = e["mean_rel"], e["p95_rel"]
        rows.append(row)
        print(f"  sweep {cells:5d} cells x {bits} bits, {per_cell:2d} rays ({basis.bytes_per_point:3d} B): against "
              f"converged rays, type 1 {row['type1_mean_rel'] * 100:.2f} %, type 12 {row['type12_mean_rel'] * 100:.2f}"
              f" %, type 15 {row['type15_mean_rel'] * 100:.2f} % (visibility {row['visibility_us_per_point']:.0f} us "
              "a point)", flush=True)
    return rows


def main(argv: list[str] | None = None) -> None:
    from skypoint.db import open_database
    from skypoint.light.sky_basis import COLUMN

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=4000, help="reference points per sample (direct rays are costly)")
    ap.add_argument("--truth-points", type=int, default=1000,
                    help="points of the converged reference (64 x 256 rays each)")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--resolution", type=int, nargs=2, default=(192, 128))
    ap.add_argument("--no-sweep", action="store_true")
    args = ap.parse_args(argv)
    info = machine()
    results: dict = {"frames": args.frames, "resolution": list(args.resolution), "reference_points": args.points,
                     "truth_points": args.truth_points, "truth": "64 x 256 stratified jittered rays a point",
                     "reference": "direct, no LOD, 471 elements x 8 rays", "samples": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("boxes", "townscape"):
            results["samples"][name] = run_sample(name, Path(tmp), args.frames, args.resolution, args.points,
                                                  args.truth_points)
        with open_database(Path(tmp) / "townscape.db") as db:
            cols = db.read(["normal"])
            vis = np.concatenate([db.read_chunk_columns(c[0], c[2], [COLUMN])[COLUMN] for c in db.chunks()])
        k = kernel_time(vis, cols["normal"])
        results["kernel"] = k
        print(f"relight kernel alone: {k['s_per_mpt']:.3f} s per million points ({k['s_per_mpt_1_thread']:.3f} on "
              f"one thread; target 0.25, moonshot 0.1); "
              f"a sky prepared in {k['sky_prepare_s'] * 1e3:.0f} ms", flush=True)
        if not args.no_sweep:
            results["sweep"] = sweep(Path(tmp), args.truth_points)
    results["peak_rss_mb"] = peak_rss_mb()
    write_result("relight", results, argv, machine_info=info)


if __name__ == "__main__":
    sys.exit(main())
