"""Playback speed on the paper workload: the boxes sample's 30-frame path at
512x512, its points acquired from the mesh the paper's way
(skypoint.testing.points_synthetic; cached under the system temp folder), and
with --db a database as well. Measures, from one run: fps of the point
renderer play uses (method "auto": the cpu single pass and display resolve
on software GL, the compute shader on a GPU), of the other point method and
of naive GL_POINTS on the same data, and the ratios to GL_POINTS; points/s,
each method's per-stage milliseconds, the time to export the 30 frames to
MP4, and the load average. fps are the best of --repeat runs, the methods
alternating, so load from other processes hits them alike.
Writes bench/results/playback.json.

    python bench/playback.py [--points 0] [--db DB] [--seconds 3] [--repeat 3]

stages_ms, compute: cull_clear (the CPU's chunk LOD and the key buffer's
clear), fast_pass, large_pass, resolve (the fullscreen pass), crack_fill
(its fill pass over the listed crack candidates); cpu: cull_clear,
cpu_splat (points_cpu's single pass, all splat sizes), cpu_resolve (its
resolve and crack fill); the frame goes up into a texture only when a
window shows it (PointRenderer.display_target), not here.

The renderer draws fewer points than the cloud holds (point LOD,
skypoint.gl.point_renderers): points_per_frame is what it drew. stages_ms are
wall milliseconds with the GPU waited for after each stage, and cpu_frame
the process's CPU ms per frame (all threads, which also counts their
waiting: compare it between versions only under the same load).
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from _common import machine, playback_workload, write_result

def stage_breakdown(source, method: str = "compute") -> dict[str, float]:
    """Mean ms per frame of each compute stage over the path (GPU waited for
    after every stage, so the sum is a little above a frame's time), and
    "cpu_frame": the process's CPU ms per frame (all of llvmpipe's threads;
    without a GPU the figure other processes on the machine disturb least,
    so compare it between runs rather than fps)."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import path_exposure
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View

    path = source.path
    k = path_exposure(source.sky, source.cloud)
    r = make_point_renderer(shared_context(), source.cloud, path.resolution, sky_map(source.sky), method)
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
    from playback_workload() or skypoint.render.export.open_source(db): the point
    renderer play uses ("method": auto's pick, its "fps", "ratio" to naive
    GL_POINTS, "points_per_second", "points_per_frame"), then per method
    (compute, cpu, points) "<method>_fps" and its runs and, for compute and
    cpu, "<method>_ratio" and "stages_ms"; "export_seconds",
    "load_average". fps: best of `repeat` runs, the methods alternating."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import export_frames
    from skypoint.render.play import benchmark
    from skypoint.gl.point_renderers import resolve_method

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
                    help="stop acquiring at this many points (0: the whole path)")
    ap.add_argument("--db", default=None, help="also measure this skypoint database")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from skypoint.render.export import open_source

    info = machine()
    t0 = time.perf_counter()
    source = playback_workload(args.points)
    report = {"synthetic": measure_playback(source, args.seconds, args.repeat)}
    report["synthetic"]["workload_seconds"] = round(time.perf_counter() - t0, 1)
    if args.db:
        report["database"] = measure_playback(open_source(args.db), args.seconds, args.repeat)
        report["database"]["db"] = str(args.db)
    print(json.dumps(report, indent=1))
    write_result("playback", report, machine_info=info)


if __name__ == "__main__":
    main()
