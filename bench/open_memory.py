"""Memory and time of opening a database for `play` / `export` (the design
rule: memory bounded by what the points need, for tens of millions of
them). Per point method, in a fresh process of its own: the seconds to
read the points (export.open_source: the database's chunks, Morton and LOD
order, surfels), to build the renderer (packing, GL buffers, the cpu
method's copy) and to draw the first frame; the peak and the steady RSS,
and both in bytes per point above the process's baseline (imports and GL
context), beside the PointCloud's own arrays (the floor any design keeps).

    python bench/open_memory.py --db DB [--methods cpu,compute,points]

The first frame's time includes compiling the cpu method's loops when they
are not in numba's cache yet (PointRenderer.compiles_first_frame, printed).
A host's first touch of fresh memory can be slow, so the seconds move with
the megabytes. Writes bench/results/open-memory.json.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

from _common import machine, write_result


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3  # kB on Linux


def measure(db: str, method: str) -> dict:
    """One method's figures, in this process (call it in a fresh one)."""
    from skypoint.gl.context import shared_context
    from skypoint.render.export import open_source, path_exposure
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View

    ctx = shared_context()
    base = _rss_mb()
    t0 = time.perf_counter()
    source = open_source(db)
    t1 = time.perf_counter()
    r = make_point_renderer(ctx, source.cloud, source.path.resolution, sky_map(source.sky), method)
    t2 = time.perf_counter()
    compiles = r.compiles_first_frame
    r.render_srgb(View.from_path(source.path, 0), path_exposure(source.sky, source.cloud))
    t3 = time.perf_counter()
    cloud = source.cloud
    n = max(cloud.n_points, 1)
    arrays = sum(a.nbytes for a in (cloud.position, cloud.rgb, cloud.footprint, cloud.lux, cloud.normal,
                                    cloud.axis_u, cloud.radii) if a is not None)
    steady, peak = _rss_mb(), _peak_mb()
    return {"method": r.method, "points": cloud.n_points, "open_s": round(t1 - t0, 2),
            "renderer_s": round(t2 - t1, 2), "first_frame_s": round(t3 - t2, 2), "compiled_first_frame": compiles,
            "baseline_mb": round(base), "steady_mb": round(steady), "peak_mb": round(peak),
            "steady_bytes_per_point": round((steady - base) * 1e6 / n),
            "peak_bytes_per_point": round((peak - base) * 1e6 / n),
            "cloud_arrays_bytes_per_point": round(arrays / n)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", required=True)
    ap.add_argument("--methods", default="cpu,compute,points")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(measure(args.db, args.child)))
        return
    info = machine()
    out = []
    for m in args.methods.split(","):
        run = subprocess.run([sys.executable, __file__, "--db", args.db, "--child", m], capture_output=True,
                             text=True)
        if run.returncode != 0:
            sys.exit(f"{m}: {run.stderr.strip().splitlines()[-1] if run.stderr.strip() else 'failed'}")
        out.append(json.loads(run.stdout.strip().splitlines()[-1]))
    report = {"db": args.db, "cores": os.cpu_count(), "runs": out}
    print(json.dumps(report, indent=1))
    write_result("open-memory", report, machine_info=info)


if __name__ == "__main__":
    main()
