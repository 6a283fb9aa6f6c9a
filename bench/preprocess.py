"""Preprocess speed and size on the paper workload (boxes: 300k triangles, 30
frames at 512x512, 471 elements) or, with --city, Den Haag with the generated
300-frame 1280x720 street path (_common.denhaag_workload). Measures points,
acquisition seconds with the per-frame split (ID draw, coverage, numpy,
store), colouring seconds, whole preprocess, bytes per point on disk and peak
memory, printed beside the targets (acquisition <= 5 s, whole preprocess
<= 20 s on the boxes; <= 10 min, <= 4 GB on the city), with the load average.
Writes bench/results/preprocess.json (preprocess-city.json with --city).

    python bench/preprocess.py [--city] [--no-colour] [--backend raycast] [--runs N]

Other scripts call run_preprocess_bench(scene, path, sky_toml, ...) -> dict.
"""
from __future__ import annotations

import argparse
import os
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

from _common import machine, peak_rss_mb, write_result

def run_preprocess_bench(scene, path, sky_toml: str | None, *, backend: str = "auto", db_path: Path | None = None,
                         elements: int | None = None, progress=None) -> dict:
    """Preprocess `scene` along `path` into a fresh database (a temporary one
    unless db_path), coloured under the sky file text `sky_toml` (None:
    acquisition only). Returns points, seconds per stage and per frame,
    sizes (bytes per point) and peak memory (MiB)."""
    from skypoint.preprocess import preprocess
    from skypoint.sky import load_sky

    with tempfile.TemporaryDirectory() as tmp:
        sky = None
        if sky_toml is not None:
            sky_file = Path(tmp) / "sky.toml"
            sky_file.write_text(sky_toml)
            sky = load_sky(sky_file)
        db = Path(db_path) if db_path is not None else Path(tmp) / "bench.db"
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        rep = preprocess(scene, path, db, sky=sky, sky_toml=sky_toml, backend=backend, elements=elements,
                         progress=progress)
        whole = time.perf_counter() - t0
        conn = sqlite3.connect(db)
        try:
            per_col = dict(conn.execute("SELECT name, SUM(LENGTH(data)) FROM chunk_columns GROUP BY name").fetchall())
            colour_bytes = conn.execute("SELECT COALESCE(SUM(LENGTH(data)), 0) FROM colour_columns").fetchone()[0]
        finally:
            conn.close()
    n = max(rep.points, 1)
    frames = max(rep.frames_acquired, 1)
    return {"triangles": scene.n_triangles, "frames": path.n_frames, "resolution": list(path.resolution),
            "points": rep.points, "acquire_s": rep.seconds["acquire"],
            "per_frame_ms": {k: 1000 * v / frames for k, v in rep.acquire_split.items()},
            "colour_s": rep.seconds.get("colour"), "elements": None if rep.colour is None else rep.colour.elements,
            "preprocess_s": whole, "point_bytes_per_point": sum(per_col.values()) / n,
            "column_bytes_per_point": {k: v / n for k, v in per_col.items()},
            "colour_bytes_per_point": colour_bytes / n, "file_bytes_per_point": rep.size_bytes / n,
            "file_mb": rep.size_bytes / 1e6, "peak_rss_mib": peak_rss_mb(),
            "load_before": load, "load_after": os.getloadavg()[0]}


def report(name: str, r: dict, city: bool) -> None:
    w, h = r["resolution"]
    print(f"workload: {name}: {r['triangles']} triangles, {r['frames']} frames at {w}x{h}")
    print(f"load average (1 min) before/after: {r['load_before']:.1f} / {r['load_after']:.1f} on {os.cpu_count()} cores")
    print(f"points: {r['points']}" + ("" if city else " (paper, boxes: ~720k)"))
    split = ", ".join(f"{k} {v:.0f}" for k, v in r["per_frame_ms"].items())
    print(f"acquisition: {r['acquire_s']:.2f} s" + ("" if city else "  (target <= 5 s)") + f"; per frame (ms): {split}")
    if r["colour_s"] is not None:
        print(f"colouring: {r['colour_s']:.2f} s ({r['elements']} elements, "
              f"{r['points'] / max(r['colour_s'], 1e-9):.0f} points/s)")
    print(f"whole preprocess: {r['preprocess_s']:.2f} s" + ("  (target <= 600 s)" if city else "  (target <= 20 s)"))
    cols = ", ".join(f"{k} {v:.1f}" for k, v in r["column_bytes_per_point"].items())
    print(f"point columns on disk: {r['point_bytes_per_point']:.1f} B/point (target <= 32); {cols}")
    print(f"colour columns: {r['colour_bytes_per_point']:.1f} B/point; database file: "
          f"{r['file_bytes_per_point']:.1f} B/point ({r['file_mb']:.1f} MB)")
    print(f"peak memory (max RSS): {r['peak_rss_mib']:.0f} MiB" + ("  (target <= 4096)" if city else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", action="store_true", help="Den Haag, 300 frames at 1280x720")
    ap.add_argument("--no-colour", action="store_true", help="acquisition only")
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--runs", type=int, default=1, help="repeat (acquisition figures vary with the load)")
    args = ap.parse_args()
    info = machine()
    if args.city:
        from _common import denhaag_workload

        scene, path, sky_toml = denhaag_workload()
        name = "city (Den Haag, bench/city_path.py)"
    else:
        from skypoint.samples.boxes import boxes_sample

        s = boxes_sample()
        scene, path, sky_toml = s.scene, s.path, s.sky_toml
        name = "boxes (paper workload)"
    runs = []
    for _ in range(args.runs):
        r = run_preprocess_bench(scene, path, None if args.no_colour else sky_toml, backend=args.backend)
        report(name, r, args.city)
        runs.append(r)
    write_result("preprocess-city" if args.city else "preprocess",
                 {"workload": name, "colour": not args.no_colour, "backend": args.backend, "runs": runs},
                 machine_info=info)


if __name__ == "__main__":
    sys.exit(main())
