"""Playback speed on the paper workload (issue 6): ~800k points at 512x512
on the boxes sample's 30-frame path. Prints, from one run: fps of the point
renderer play uses (method "auto": the cpu single pass and display resolve
on software GL, the compute shader on a GPU), of the other point method and
of naive GL_POINTS on the same data, and the ratios to GL_POINTS; points/s,
each method's per-stage milliseconds (the bottleneck), the time to export
the 30 frames to MP4, and the machine's load average.

    python bench/playback.py [--points 0] [--db DB] [--seconds 3] [--repeat 3]

Without --db the points are acquired from the mesh the paper's way
(skypoint.testing.points_synthetic; cached under the system temp folder);
with --db the same figures are printed for the synthetic workload and the
database. fps are the best of --repeat runs, the methods alternating, so
load from other processes hits them alike.
Targets: >= 60 fps without a GPU (2 cores, llvmpipe), >= 7x naive; on a
GPU >= 1e9 points/s; export of 30 frames <= 5 s.

stages_ms, compute: cull_clear (the CPU's chunk LOD and the key buffer's
clear), fast_pass, large_pass, resolve (the fullscreen pass), crack_fill
(its fill pass over the listed crack candidates); cpu: cull_clear,
cpu_splat (points_cpu's single pass, all splat sizes), cpu_resolve (its
resolve and crack fill); the frame goes up into a texture only when a
window shows it (PointRenderer.display_target), not here.

The renderer draws fewer points than the cloud holds (point LOD,
skypoint.gl.points): points_per_frame is what it drew. On a
shared machine fps follow the other processes' load; stages_ms are wall
milliseconds with the GPU waited for after each stage, and cpu_frame the
process's CPU ms per frame (all threads, which also counts their waiting:
compare it between versions only under the same load).
Boxes workload on a 2.1 GHz host (load 0.8-1.0), session 8: compute 30-33
fps, GL_POINTS 11-12, ratio 2.8; stages fast 17.5, large 3.5, resolve 6.1,
crack fill 0.2 ms. llvmpipe runs every branch any lane of a SIMD row takes,
so code that few pixels or points need costs all; the cpu method's loops
branch per point.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np


#: Bumped when acquire_points' rule changes, so the cached workload is rebuilt
#: (2: a crack the resolve filled is a hole, not covered).
WORKLOAD_RULE = 2


def workload(n_points: int = 0):
    """The boxes sample's path, its points acquired from the mesh the paper's
    way, stopping at n_points (0: every frame's, 803k; the paper had ~720k)."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import PlaybackSource
    from skypoint.points.cloud import make_cloud
    from skypoint.testing.points_synthetic import acquire_points
    from skypoint.samples.boxes import boxes_sample
    from skypoint.sky.model import make_sky, make_sun

    sample = boxes_sample()
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(40.0, 150.0, 75000.0))
    path = sample.path
    from skypoint import defaults

    # the points acquired depend on the surfels' shape (coverage by drawing)
    cache = Path(tempfile.gettempdir()) / (f"skypoint_bench_playback_{n_points}_{path.fingerprint()[:8]}"
                                           f"_e{defaults.SURFEL_MAX_ELONGATION:g}_v{WORKLOAD_RULE}.npz")
    if cache.exists():
        pts = dict(np.load(cache))
    else:
        pts = acquire_points(shared_context(), sample.scene, path, sky, limit=n_points or None)
        np.savez(cache, **pts)
    cloud = make_cloud(pts["position"], pts["rgb"], pts["footprint"], pts["lux"], pts["normal"],
                       path.eyes[pts["frame"]])
    return PlaybackSource(cloud, path, sky, "boxes_sample")


def stage_breakdown(source, method: str = "compute") -> dict[str, float]:
    """Mean ms per frame of each compute stage over the path (GPU waited for
    after every stage, so the sum is a little above a frame's time), and
    "cpu_frame": the process's CPU ms per frame (all of llvmpipe's threads;
    without a GPU the figure other processes on the machine disturb least,
    so compare it between runs rather than fps)."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import path_exposure
    from skypoint.gl.points import PointRenderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View

    path = source.path
    k = path_exposure(source.sky, source.cloud)
    r = PointRenderer(shared_context(), source.cloud, path.resolution, sky_map(source.sky), method)
    views = [View.from_path(path, f) for f in range(path.n_frames)]
    r.render_srgb(views[0], k)
    cpu = []
    for _ in range(2):
        c0 = time.process_time()
        for v in views:
            r.render_srgb(v, k)
        cpu.append(1e3 * (time.process_time() - c0) / len(views))
    r.profile = True
    for v in views:
        r.render_srgb(v, k)
    r.release()
    out = {name: round(ms / path.n_frames, 2) for name, ms in r.stage_ms.items() if name != "before"}
    out["cpu_frame"] = round(min(cpu), 2)
    return out


def measure_playback(source, seconds: float = 3.0, repeat: int = 3, export: bool = True) -> dict:
    """Playback figures of one PlaybackSource (points + path + sky), e.g.
    from workload() or skypoint.render.export.open_source(db): the point
    renderer play uses ("method": auto's pick, its "fps", "ratio" to naive
    GL_POINTS, "points_per_second", "points_per_frame"), then per method
    (compute, cpu, points) "<method>_fps" and its runs and, for compute and
    cpu, "<method>_ratio" and "stages_ms"; "export_seconds",
    "load_average". fps: best of `repeat` runs, the methods alternating."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import export_frames
    from skypoint.render.play import benchmark
    from skypoint.gl.points import resolve_method

    load0 = os.getloadavg()[0]
    methods = ("compute", "cpu", "points")
    runs: dict[str, list[dict]] = {m: [] for m in methods}
    for _ in range(repeat):
        for m in methods:
            runs[m].append(benchmark(source, m, seconds / repeat))
    best = {m: max(r, key=lambda b: b["fps"]) for m, r in runs.items()}
    auto = resolve_method(shared_context(), "auto")
    naive = best["points"]["fps"]
    out = {"points": source.cloud.n_points, "resolution": best[auto]["resolution"], "frames": source.path.n_frames,
           "renderer": best[auto]["renderer"], "method": auto, "fps": round(best[auto]["fps"], 1),
           "ratio": round(best[auto]["fps"] / naive, 2),
           "points_per_second": round(best[auto]["points_per_second"]),
           "points_per_frame": round(best[auto]["points_per_second"] / best[auto]["fps"])}
    for m in methods:
        name = "gl_points" if m == "points" else m
        out[f"{name}_fps"] = round(best[m]["fps"], 1)
        out[f"{name}_fps_runs"] = [round(b["fps"], 1) for b in runs[m]]
        if m != "points":
            out[f"{m}_ratio"] = round(best[m]["fps"] / naive, 2)
    out["stages_ms"] = {m: stage_breakdown(source, m) for m in ("compute", "cpu")}
    if export:
        with tempfile.TemporaryDirectory() as tmp:
            exp = export_frames(source, Path(tmp) / "bench.mp4", "mp4", progress=False)
        out["export_seconds"] = round(exp.seconds, 2)
        out["export_frames"] = exp.frames
    out["load_average"] = [round(load0, 2), round(os.getloadavg()[0], 2)]
    out["cores"] = os.cpu_count()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=0,
                    help="stop acquiring at this many points (0: the whole path, 803k)")
    ap.add_argument("--db", default=None, help="also measure this skypoint database")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from skypoint.render.export import open_source

    t0 = time.perf_counter()
    source = workload(args.points)
    report = {"synthetic": measure_playback(source, args.seconds, args.repeat)}
    report["synthetic"]["workload_seconds"] = round(time.perf_counter() - t0, 1)
    if args.db:
        report["database"] = measure_playback(open_source(args.db), args.seconds, args.repeat)
        report["database"]["db"] = str(args.db)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
