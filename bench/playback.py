"""Playback speed on the paper workload (issue 6): ~720k points at 512x512
on the boxes sample's 30-frame path. Prints the compute rasteriser's and
naive GL_POINTS' fps measured in the same run, their ratio, points/s, and
the time to export the 30 frames to MP4.

    python bench/playback.py [--points 720000] [--db DB] [--seconds 3]

Without --db the points are acquired from the mesh the paper's way
(skypoint.render.points_synthetic; cached under the system temp folder).
Targets: >= 60 fps without a GPU (2 cores, llvmpipe), >= 7x naive; on a
GPU >= 1e9 points/s; export of 30 frames <= 5 s.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def workload(n_points: int):
    from skypoint.gl.context import shared_context
    from skypoint.render.export import PlaybackSource
    from skypoint.render.points_cloud import make_cloud
    from skypoint.render.points_synthetic import acquire_points
    from skypoint.samples.boxes import boxes_sample
    from skypoint.sky.model import make_sky, make_sun

    sample = boxes_sample()
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(40.0, 150.0, 75000.0))
    path = sample.path
    cache = Path(tempfile.gettempdir()) / f"skypoint_bench_playback_{n_points}_{path.fingerprint()[:8]}.npz"
    if cache.exists():
        pts = dict(np.load(cache))
    else:
        pts = acquire_points(shared_context(), sample.scene, path, sky, limit=n_points)
        np.savez(cache, **pts)
    cloud = make_cloud(pts["position"], pts["rgb"], pts["footprint"], pts["lux"], pts["normal"],
                       path.eyes[pts["frame"]])
    return PlaybackSource(cloud, path, sky, "boxes_sample")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=720_000)
    ap.add_argument("--db", default=None, help="a skypoint database instead of synthetic points")
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    from skypoint.render.export import export_frames, open_source
    from skypoint.render.play import benchmark

    t0 = time.perf_counter()
    source = open_source(args.db) if args.db else workload(args.points)
    prep = time.perf_counter() - t0
    compute = benchmark(source, "compute", args.seconds)
    naive = benchmark(source, "points", args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        exp = export_frames(source, Path(tmp) / "bench.mp4", "mp4", progress=False)
    report = {"points": source.cloud.n_points, "resolution": compute["resolution"], "frames": source.path.n_frames,
              "renderer": compute["renderer"], "compute_fps": round(compute["fps"], 1),
              "gl_points_fps": round(naive["fps"], 1), "ratio": round(compute["fps"] / naive["fps"], 2),
              "compute_points_per_second": round(compute["points_per_second"]),
              "export_seconds": round(exp.seconds, 2), "export_frames": exp.frames,
              "workload_seconds": round(prep, 1)}
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
