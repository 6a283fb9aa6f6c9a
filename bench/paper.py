"""Reproduce the paper's §5 experiments end to end and publish the figures.

On `skypoint sample boxes` (300k triangles, 471 elements, 512x512, 30 frames),
or on a real city with --scene FILE... --path PATH.json:
  * the still image, full vs LOD (time, mean 8-bit difference);
  * the animation: re-rendering every frame directly vs preprocess + point
    playback (points acquired, acquisition time, colouring time, playback fps);
  * LOD vs --no-lod colouring of the database (time, mean |dE|/E), and a mu sweep.
Each figure is measured in the same run as its baseline and printed as a ratio
beside the paper's number. Results go to bench/results/paper-<name>.json;
RESULTS.md (one column per paper-*.json) and the plots are rewritten from all
of them.

Run: python bench/paper.py                      # the paper workload
     python bench/paper.py --name denhaag --scene ../shared/data/cities/denhaag/denhaag.obj \
         --scene ../shared/data/cities/denhaag/denhaag_terrain.obj --path city_path.json --sky SKY.toml
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import tomllib
import time
import warnings
from pathlib import Path

import numpy as np

from _common import HERE, PAPER, machine, peak_rss_mb, still_compare, write_result




def rerender_experiment(scene, sky, path, elements, n_timed: int) -> dict:
    """The animation by re-rendering frames directly (LOD on), timed on n_timed
    evenly spaced frames and scaled to the whole path."""
    from skypoint.render.still import render_frame

    frames = np.unique(np.linspace(0, path.n_frames - 1, max(1, min(n_timed, path.n_frames))).astype(int))
    t = time.perf_counter()
    for k in frames:
        render_frame(scene, sky, path, int(k), lod=True, elements=elements)
    per = (time.perf_counter() - t) / len(frames)
    return {"rerender_s_per_frame": per, "rerender_total_s": per * path.n_frames,
            "rerender_frames_timed": int(len(frames))}


def warm_up(scene, sky, n_elements: int) -> None:
    """Compile the colouring's loops (numba, cached on disk, recompiled after
    an edit or on a fresh install) outside the timings: each residual, on
    points at the first triangles' centres."""
    from skypoint.backends import IlluminanceEngine
    from skypoint.light.result import LodInputs
    from skypoint.sky import split_sky

    k = min(scene.n_triangles, 4000)
    p = scene.corners[:k].mean(axis=1)
    n = scene.face_normals[:k]
    lod = LodInputs(np.full(k, 10.0), np.full(k, 1e-4), np.ones(k))
    elements = split_sky(sky, elements=n_elements)
    for residual in ("pooled", "sampled"):
        engine = IlluminanceEngine(scene, elements, sky.sun, backend="raycast", residual=residual)
        engine.evaluate(p, n, lod)
    engine.evaluate(p, n)                                   # no LOD (the same loops whatever the residual)


def database_experiment(scene, sky, sky_toml, path, n_elements: int, db_path: Path) -> dict:
    """preprocess (acquire + LOD colouring, the pooled residual), --no-lod and
    --lod-residual sampled recolourings, playback fps."""
    from skypoint.db import open_database
    from skypoint.preprocess import preprocess
    from skypoint.render.export import open_source
    from skypoint.render.play import benchmark

    warm_up(scene, sky, n_elements)
    t = time.perf_counter()
    rep = preprocess(scene, path, db_path, sky=sky, sky_toml=sky_toml, lod=True, elements=n_elements)
    whole = time.perf_counter() - t
    t = time.perf_counter()
    rep_full = preprocess(scene, path, db_path, sky=sky, sky_toml=sky_toml, lod=False, elements=n_elements)
    full_colour = time.perf_counter() - t
    t = time.perf_counter()
    rep_sampled = preprocess(scene, path, db_path, sky=sky, sky_toml=sky_toml, lod=True, elements=n_elements,
                             residual="sampled")
    sampled_colour = time.perf_counter() - t
    keys = {True: rep.colour.key, False: rep_full.colour.key, "sampled": rep_sampled.colour.key}
    with open_database(db_path, "r") as db:
        lod_cols, full_cols, sampled_cols = (db.read(["sky_lux", "sun_lux", "elements_used"], colouring=keys[k])
                                             for k in (True, False, "sampled"))
        per_frame = [count for _, _, count, _ in db.chunks(range(path.n_frames))]
    e_full = full_cols["sky_lux"].astype(np.float64) + full_cols["sun_lux"]
    ok = e_full > 1.0

    def errors(cols) -> tuple[float, float]:
        """Mean |dE|/E against --no-lod: sky + sun, and sky alone."""
        e = cols["sky_lux"].astype(np.float64) + cols["sun_lux"]
        sky = np.abs(cols["sky_lux"].astype(np.float64) - full_cols["sky_lux"])[ok] / np.maximum(
            full_cols["sky_lux"][ok], 1e-9)
        return float(np.mean(np.abs(e - e_full)[ok] / e_full[ok])), float(sky.mean())

    (lod_err, lod_sky_err), (sampled_err, sampled_sky_err) = errors(lod_cols), errors(sampled_cols)
    reference = reference_errors(scene, sky, n_elements, db_path, {k: c["sky_lux"] for k, c in
                                                                  ((True, lod_cols), (False, full_cols),
                                                                   ("sampled", sampled_cols))})
    source = open_source(db_path, keys[True])
    # best of 3 alternating runs each, so another process's load hits all alike;
    # "auto" is what play and export use (the cpu method on software GL)
    runs = [(benchmark(source, "auto"), benchmark(source, "compute"), benchmark(source, "points")) for _ in range(3)]
    fast = max((f for f, _, _ in runs), key=lambda b: b["fps"])
    shader = max((c for _, c, _ in runs), key=lambda b: b["fps"])
    naive = max((n for _, _, n in runs), key=lambda b: b["fps"])
    return {"points": rep.points, "acquire_s": rep.seconds.get("acquire", float("nan")),
            "colour_s": rep.seconds.get("colour", float("nan")), "preprocess_s": whole,
            "colour_nolod_s": full_colour, "colour_lod_speedup": full_colour / max(rep.seconds.get("colour", 1e-9), 1e-9),
            "colour_lod_mean_rel_err": lod_err, "colour_lod_sky_mean_rel_err": lod_sky_err,
            "colour_sampled_s": sampled_colour, "colour_sampled_speedup": full_colour / max(sampled_colour, 1e-9),
            "colour_sampled_mean_rel_err": sampled_err, "colour_sampled_sky_mean_rel_err": sampled_sky_err,
            "colour_nolod_ref_err": reference[False], "colour_lod_ref_err": reference[True],
            "colour_sampled_ref_err": reference["sampled"],
            "elements_used_lod": float(lod_cols["elements_used"].mean()),
            "elements_used_nolod": float(full_cols["elements_used"].mean()),
            "playback_fps": fast["fps"], "playback_method": fast["method"], "playback_compute_fps": shader["fps"],
            "playback_naive_fps": naive["fps"],
            "playback_ratio": fast["fps"] / naive["fps"], "db_bytes": os.path.getsize(db_path),
            "points_per_frame": per_frame, "_db_keys": keys}


def reference_errors(scene, sky, n_elements: int, db_path: Path, sky_lux: dict, sample: int = 50_000) -> dict:
    """Mean |dE|/E of sky lux of each colouring (sky_lux: {name: (N,) per
    point}) against a converged reference, 16 rays per element, on a random
    sample of the database's points: LOD off's own noise is what LOD errors
    are measured against, so this says how far each is from the light itself."""
    from skypoint.db import open_database
    from skypoint.backends import IlluminanceEngine
    from skypoint.sky import split_sky

    with open_database(db_path, "r") as db:
        cols = db.read(["position", "normal"])
    idx = np.sort(np.random.default_rng(1).choice(len(cols["position"]), min(sample, len(cols["position"])),
                                                  replace=False))
    engine = IlluminanceEngine(scene, split_sky(sky, elements=n_elements), sky.sun, backend="raycast", samples=16)
    try:
        ref = engine.evaluate(cols["position"][idx].astype(np.float64), cols["normal"][idx].astype(np.float64))
    finally:
        engine.close()
    ok = ref.sky_lux > 1.0
    return {k: float(np.mean(np.abs(v[idx].astype(np.float64) - ref.sky_lux)[ok] / ref.sky_lux[ok]))
            for k, v in sky_lux.items()}


def mu_sweep(scene, sky, path, elements, db_path: Path, keys: dict, factors=(1 / 32, 1 / 8, 1 / 2, 1, 2, 8, 64),
             sample: int = 40_000) -> list[dict]:
    """LOD error vs speed-up as mu varies, on a random sample of the database's
    points, with the sampled residual (the pooled one keeps its 2 brightest
    elements whatever mu, and pools over the whole database, not a sample).
    One engine for every run: its BVH is built once, as in a colouring, so
    the times are the evaluation's alone."""
    from skypoint.db import open_database
    from skypoint.backends import IlluminanceEngine
    from skypoint.light.lod import default_mu
    from skypoint.light.result import LodInputs

    with open_database(db_path, "r") as db:
        cols = db.read(["position", "normal", "nearest_distance", "footprint", "cos_view"])
    rng = np.random.default_rng(0)
    idx = rng.choice(len(cols["position"]), min(sample, len(cols["position"])), replace=False)
    p, n = cols["position"][idx].astype(np.float64), cols["normal"][idx].astype(np.float64)
    lod = LodInputs(cols["nearest_distance"][idx].astype(np.float64), cols["footprint"][idx].astype(np.float64),
                    cols["cos_view"][idx].astype(np.float64))
    engine = IlluminanceEngine(scene, elements, sky.sun, pixel_solid_angle=path.centre_pixel_solid_angle,
                               residual="sampled")
    engine.evaluate(p[:1000], n[:1000])                      # compile, warm up
    t = time.perf_counter()
    full = engine.evaluate(p, n)
    t_full = time.perf_counter() - t
    e_full = full.sky_lux + full.sun_lux
    ok = e_full > 1.0
    sky_ok = full.sky_lux > 1.0
    mu0 = default_mu(elements, sky.sun, "sampled")
    out = []
    try:
        for f in factors:
            engine.mu = mu0 * f
            t = time.perf_counter()
            r = engine.evaluate(p, n, lod)
            dt = time.perf_counter() - t
            e = r.sky_lux + r.sun_lux
            out.append({"mu": mu0 * f, "mu_factor": f, "speedup": t_full / dt, "seconds": dt,
                        "mean_rel_err": float(np.mean(np.abs(e - e_full)[ok] / e_full[ok])),
                        "mean_rel_err_sky": float(np.mean(np.abs(r.sky_lux - full.sky_lux)[sky_ok]
                                                          / full.sky_lux[sky_ok])),
                        "elements_used": float(r.elements_used.mean())})
    finally:
        engine.close()
    return out


def plots(all_results: dict[str, dict], out: Path) -> list[Path]:
    """Time per stage, LOD error vs speed-up, points added per frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    fig, ax = plt.subplots(figsize=(7, 3.6))
    names = list(all_results)
    stages = [("acquire_s", "acquisition"), ("colour_s", "colouring (LOD)"), ("colour_nolod_s", "colouring (no LOD)"),
              ("still_full_s", "still, full"), ("still_lod_s", "still, LOD"), ("rerender_total_s", "re-render all frames")]
    width = 0.8 / max(1, len(names))
    for i, name in enumerate(names):
        vals = [all_results[name].get(k, np.nan) for k, _ in stages]
        ax.barh(np.arange(len(stages)) + i * width, vals, width, label=name)
    ax.set_yticks(np.arange(len(stages)) + width * (len(names) - 1) / 2, [s for _, s in stages])
    ax.set_xscale("log")
    ax.set_xlabel("seconds (log)")
    files.append(_finish(fig, ax, "Time per stage", out / "paper_stages.png"))

    fig, ax = plt.subplots(figsize=(5, 3.6))
    for name, r in all_results.items():
        sweep = r.get("mu_sweep") or []
        if sweep:
            line, = ax.plot([s["speedup"] for s in sweep], [100 * s["mean_rel_err"] for s in sweep], "o-",
                            label=f"{name} (sky + sun)")
            if all("mean_rel_err_sky" in s for s in sweep):
                ax.plot([s["speedup"] for s in sweep], [100 * s["mean_rel_err_sky"] for s in sweep], "s--",
                        color=line.get_color(), label=f"{name} (sky only)")
            for s in sweep:
                ax.annotate(f"μ×{s['mu_factor']:g}", (s["speedup"], 100 * s["mean_rel_err"]), fontsize=7)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.axvline(3.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("LOD speed-up (×)")
    ax.set_ylabel("mean |ΔE|/E (%)")
    files.append(_finish(fig, ax, "LOD error vs speed-up as μ varies (sampled residual)", out / "paper_lod_sweep.png"))

    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name, r in all_results.items():
        ppf = r.get("points_per_frame") or []
        ax.plot(np.arange(len(ppf)), ppf, "o-", ms=3, label=name)
    ax.set_yscale("log")
    ax.set_xlabel("frame")
    ax.set_ylabel("points added")
    files.append(_finish(fig, ax, "Points added per frame (ID-buffer acquisition)", out / "paper_points_per_frame.png"))
    return files


def _finish(fig, ax, title: str, path: Path) -> Path:
    """Title, legend and layout of one figure, saved to path and closed."""
    import matplotlib.pyplot as plt

    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


ROWS = [("points", "points acquired", "{:,.0f}"), ("acquire_s", "acquisition (s)", "{:.1f}"),
        ("colour_s", "colouring, LOD, the default pooled residual (s)", "{:.1f}"), ("preprocess_s", "whole preprocess (s)", "{:.1f}"),
        ("colour_nolod_s", "colouring, no LOD (s)", "{:.1f}"), ("colour_lod_speedup", "colouring LOD speed-up (×)", "{:.2f}"),
        ("colour_lod_mean_rel_err", "colouring LOD mean \\|ΔE\\|/E (sky + sun)", "{:.2%}"),
        ("colour_lod_sky_mean_rel_err", "colouring LOD mean \\|ΔE\\|/E (sky only)", "{:.2%}"),
        ("colour_sampled_s", "colouring, LOD with the sampled residual (s)", "{:.1f}"),
        ("colour_sampled_speedup", "colouring sampled-residual LOD speed-up (×)", "{:.2f}"),
        ("colour_sampled_mean_rel_err", "colouring sampled-residual LOD mean \\|ΔE\\|/E (sky + sun)", "{:.2%}"),
        ("colour_sampled_sky_mean_rel_err", "colouring sampled-residual LOD mean \\|ΔE\\|/E (sky only)", "{:.2%}"),
        ("colour_nolod_ref_err", "sky lux from a converged reference¹, no LOD", "{:.2%}"),
        ("colour_lod_ref_err", "sky lux from a converged reference¹, LOD", "{:.2%}"),
        ("colour_sampled_ref_err", "sky lux from a converged reference¹, sampled-residual LOD", "{:.2%}"),
        ("playback_fps", "point playback, play's default method (fps)", "{:.1f}"),
        ("playback_compute_fps", "point playback, the compute shader (fps)", "{:.1f}"),
        ("playback_naive_fps", "naive GL_POINTS (fps)", "{:.1f}"),
        ("playback_ratio", "playback / naive (×)", "{:.2f}"),
        ("rerender_s_per_frame", "re-render one frame directly (s)", "{:.1f}"),
        ("rerender_total_s", "re-render the whole path (s)", "{:.0f}"),
        ("still_full_s", "still, every element (s)", "{:.1f}"), ("still_lod_s", "still, LOD (s)", "{:.1f}"),
        ("still_speedup", "still LOD speed-up (×)", "{:.2f}"),
        ("still_mean_diff_8bit", "still LOD mean 8-bit difference", "{:.2f}"),
        ("still_pixel_lod_s", "still, per-pixel LOD (s)", "{:.1f}"),
        ("still_pixel_speedup", "still per-pixel LOD speed-up (×)", "{:.2f}"),
        ("still_pixel_mean_diff_8bit", "still per-pixel LOD mean 8-bit difference", "{:.2f}"),
        ("still_pool_lod_s", "still, per-pixel LOD, residual pooled 5×5 (s)", "{:.2f}"),
        ("still_pool_speedup", "still pooled LOD speed-up (×)", "{:.2f}"),
        ("still_pool_mean_diff_8bit", "still pooled LOD mean 8-bit difference", "{:.2f}"),
        ("db_bytes", "database size (bytes)", "{:,.0f}")]


def load_results(results_dir: Path) -> dict[str, dict]:
    """{column name: figures} of every results_dir/paper-<name>.json, each
    file's "results" with its "machine" and "date" beside them."""
    out = {}
    for p in sorted(results_dir.glob("paper-*.json")):
        doc = json.loads(p.read_text())
        out[p.stem.removeprefix("paper-")] = {**doc["results"], "machine": doc["machine"], "date": doc["date"]}
    return out


def results_markdown(all_results: dict[str, dict], out: Path = HERE) -> str:
    names = list(all_results)
    lines = ["# skypoint: the paper's experiments, reproduced", "",
             "Written by `python bench/paper.py` (one column per `bench/results/paper-*.json`). The paper's column is "
             "Takada, Dobashi & Yamamoto §5 (Athlon XP 1700+, GeForce3). Each skypoint figure was measured in the "
             "same run as its baseline.", "",
             "| | paper | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for key, label, fmt in ROWS:
        paper = PAPER.get(key)
        cells = [fmt.format(paper) if paper is not None else "—"]
        for n in names:
            v = all_results[n].get(key)
            cells.append(fmt.format(v) if isinstance(v, (int, float)) and np.isfinite(v) else "—")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "¹ Mean \\|ΔE\\|/E of sky lux against 16 rays per element on 50,000 of the database's points "
              "(the LOD errors above are against no LOD, itself one jittered ray per element).",
              "", "## Machines", ""]
    for n in names:
        m = all_results[n].get("machine", {})
        w = all_results[n].get("workload", {})
        lines.append(f"- **{n}**: {w.get('triangles', '?'):,} triangles, {w.get('frames', '?')} frames at "
                     f"{w.get('resolution', '?')}, {w.get('elements', '?')} sky elements; {m.get('cpu', '?')}, "
                     f"{m.get('cores', '?')} cores, GL: {m.get('gl', '?')}, load average {m.get('load_average', 0):.1f} "
                     f"at the start, {all_results[n].get('date', '')}; re-render timed on "
                     f"{all_results[n].get('rerender_frames_timed', '?')} frames and scaled to the path; "
                     f"play's default point method: {all_results[n].get('playback_method', 'compute')}.")
    lines += ["", "## Figures", "", "![time per stage](paper_stages.png)", "",
              "![LOD error vs speed-up](paper_lod_sweep.png)", "", "![points per frame](paper_points_per_frame.png)", ""]
    for n in names:
        for pic in ("sky", "still_lod", "playback"):
            if (out / f"paper_{n}_{pic}.png").exists():
                lines.append(f"![{n} {pic}](paper_{n}_{pic}.png)")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--name", default="boxes", help="column name (results/paper-<name>.json)")
    ap.add_argument("--scene", action="append", help="scene files (default: the boxes sample)")
    ap.add_argument("--path", dest="path_file", help="camera path JSON (with --scene)")
    ap.add_argument("--sky", dest="sky_file", help="sky TOML (default: the boxes sample's clear sky)")
    ap.add_argument("--elements", type=int, default=471)
    ap.add_argument("--frame", type=int, default=None, help="frame of the still experiment (default: middle)")
    ap.add_argument("--rerender-frames", type=int, default=6, help="frames timed for the direct re-render")
    ap.add_argument("--keep-db", type=Path, default=None, help="keep the database here")
    ap.add_argument("--out", type=Path, default=HERE, help="folder for RESULTS.md, plots and results/")
    ap.add_argument("--smoke", action="store_true",
                    help="a tiny run (3k triangles, 8 frames at 96x96, 40 elements) that checks the script works")
    args = ap.parse_args(argv)
    out = args.out
    results_dir = out / "results"
    out.mkdir(parents=True, exist_ok=True)

    from skypoint.camera.path import load_path
    from skypoint.samples.boxes import boxes_sample
    from skypoint.scene import load_scene
    from skypoint.sky import sky_from_dict, split_sky
    from skypoint.sky.plot import plot_sky

    warnings.simplefilter("ignore")
    sample = boxes_sample(3000 if args.smoke else 300_000)
    if args.smoke:
        import dataclasses

        sample = dataclasses.replace(sample, path=dataclasses.replace(
            sample.path, eyes=sample.path.eyes[::4], targets=sample.path.targets[::4], resolution=(96, 96)))
        args.elements, args.rerender_frames = 40, 2
    if args.scene:
        if not args.path_file:
            sys.exit("--scene needs --path")
        scene = load_scene(args.scene)
        path = load_path(args.path_file).relative_to(scene.origin)     # path files are in world coordinates
    else:
        scene, path = sample.scene, sample.path
    sky_toml = Path(args.sky_file).read_text() if args.sky_file else sample.sky_toml
    sky = sky_from_dict(tomllib.loads(sky_toml), args.sky_file)
    elements = split_sky(sky, elements=args.elements)
    frame = path.n_frames // 2 if args.frame is None else args.frame
    info = machine()
    res: dict = {"smoke": bool(args.smoke), "workload": {"triangles": scene.n_triangles, "frames": path.n_frames,
                              "resolution": "x".join(map(str, path.resolution)), "elements": len(elements)}}
    print(f"[{args.name}] {scene.n_triangles} triangles, {path.n_frames} frames, {len(elements)} elements", flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="skypoint-paper-"))
    db_path = args.keep_db or tmp / "paper.db"
    if db_path.exists():
        db_path.unlink()
    try:
        res.update(database_experiment(scene, sky, sky_toml, path, len(elements), db_path))
        print(f"  database: {res['points']:,} points, acquire {res['acquire_s']:.1f} s, colour {res['colour_s']:.1f} s "
              f"(no LOD {res['colour_nolod_s']:.1f} s), playback {res['playback_fps']:.1f} fps", flush=True)
        res["mu_sweep"] = mu_sweep(scene, sky, path, elements, db_path, res.pop("_db_keys"))
        print("  mu sweep (error of sky + sun, of sky): " + ", ".join(
            f"×{s['mu_factor']:g}: {s['speedup']:.2f}x {s['mean_rel_err']:.2%} {s['mean_rel_err_sky']:.2%}"
                                          for s in res["mu_sweep"]), flush=True)
        still = still_compare(scene, sky, path, elements, frame, repeat=3)
        a, b = still.pop("_images")
        res.update({k: v for k, v in still.items() if not k.startswith("_")})  # "_": images, not figures
        print(f"  still: full {res['still_full_s']:.1f} s, LOD {res['still_lod_s']:.1f} s, "
              f"diff {res['still_mean_diff_8bit']:.2f}/255; per-pixel LOD {res['still_pixel_lod_s']:.1f} s, "
              f"diff {res['still_pixel_mean_diff_8bit']:.2f}/255; pooled {res.get('still_pool_lod_s', float('nan')):.2f} s, "
              f"diff {res.get('still_pool_mean_diff_8bit', float('nan')):.2f}/255", flush=True)
        res.update(rerender_experiment(scene, sky, path, elements, args.rerender_frames))
        print(f"  re-render: {res['rerender_s_per_frame']:.1f} s per frame", flush=True)
        from PIL import Image

        Image.fromarray(b).save(out / f"paper_{args.name}_still_lod.png")
        plot_sky(sky, elements, out / f"paper_{args.name}_sky.png")
        from skypoint.render.export import open_source
        from skypoint.gl.point_renderers import make_point_renderer
        from skypoint.points.sky import sky_map
        from skypoint.camera.view import View
        from skypoint.render.export import path_exposure
        from skypoint.gl.context import shared_context

        src = open_source(db_path)
        r = make_point_renderer(shared_context(), src.cloud, path.resolution, sky_map(src.sky), "compute")
        Image.fromarray(r.render_srgb(View.from_path(path, frame), path_exposure(src.sky, src.cloud))).save(
            out / f"paper_{args.name}_playback.png")
        r.release()
    finally:
        if args.keep_db is None:
            shutil.rmtree(tmp, ignore_errors=True)
    res["peak_rss_mb"] = peak_rss_mb()
    write_result(f"paper-{args.name}", res, argv, results_dir, machine_info=info)
    all_results = load_results(results_dir)
    plots(all_results, out)
    (out / "RESULTS.md").write_text(results_markdown(all_results, out))
    print(results_markdown({args.name: all_results[args.name]}, out))


if __name__ == "__main__":
    main()
