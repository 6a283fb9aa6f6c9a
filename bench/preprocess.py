"""Preprocess speed and size on the paper workload (boxes: 300k triangles, 30
frames at 512x512, 471 elements) or, with --city, Den Haag with a generated
300-frame 1280x720 street path. Prints points, seconds per stage, bytes per
point on disk, peak memory. Targets (2-core llvmpipe machine): acquisition
<= 5 s, whole preprocess <= 20 s (boxes); <= 10 min, <= 4 GB (city).

    python bench/preprocess.py [--city] [--no-colour] [--backend raycast]
"""
from __future__ import annotations

import argparse
import resource
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CITY = REPO.parent / "shared" / "data" / "cities" / "denhaag"


def city_workload():
    """Den Haag + terrain, a 300-frame 1280x720 path along a street at 1.7 m."""
    from skypoint.camera_path import interpolate, make_path
    from skypoint.samples.boxes import SKY_TOML
    from skypoint.scene import load_scene

    scene = load_scene([CITY / "denhaag.obj", CITY / "denhaag_terrain.obj"])
    lo, hi = scene.bounds
    c = (lo + hi) / 2
    span = hi - lo
    ground = float(np.percentile(scene.vertices[:, 2], 5))
    keys = np.array([[c[0] - 0.35 * span[0], c[1] - 0.3 * span[1]], [c[0], c[1] - 0.05 * span[1]],
                     [c[0] + 0.3 * span[0], c[1] + 0.3 * span[1]]])
    keys = np.column_stack([keys, np.full(3, ground + 1.7)])
    eyes = interpolate(keys, 300, "catmull-rom")
    ahead = np.gradient(eyes, axis=0)
    ahead /= np.linalg.norm(ahead, axis=1, keepdims=True)
    path = make_path(eyes, eyes + ahead * 50.0, (1280, 720), fov_y=60.0, near=0.3, far=float(2 * span.max()))
    return scene, path, SKY_TOML


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", action="store_true", help="Den Haag, 300 frames at 1280x720")
    ap.add_argument("--no-colour", action="store_true", help="acquisition only")
    ap.add_argument("--backend", default="auto")
    args = ap.parse_args()
    from skypoint.db import open_database, preprocess
    from skypoint.sky import load_sky

    if args.city:
        scene, path, sky_toml = city_workload()
    else:
        from skypoint.samples.boxes import boxes_sample

        s = boxes_sample()
        scene, path, sky_toml = s.scene, s.path, s.sky_toml
    with tempfile.TemporaryDirectory() as tmp:
        sky_file = Path(tmp) / "sky.toml"
        sky_file.write_text(sky_toml)
        sky = None if args.no_colour else load_sky(sky_file)
        db = Path(tmp) / "bench.db"
        t0 = time.perf_counter()
        rep = preprocess(scene, path, db, sky=sky, sky_toml=sky_toml, backend=args.backend)
        total = time.perf_counter() - t0
        with open_database(db) as d:
            size_colour = 0
            conn = sqlite3.connect(db)
            size_colour = conn.execute("SELECT COALESCE(SUM(LENGTH(data)), 0) FROM colour_columns").fetchone()[0]
            size_points = conn.execute("SELECT COALESCE(SUM(LENGTH(data)), 0) FROM chunk_columns").fetchone()[0]
            per_col = conn.execute("SELECT name, SUM(LENGTH(data)) FROM chunk_columns GROUP BY name").fetchall()
            conn.close()
            n = d.n_points
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB (Linux)
    name = "city (Den Haag)" if args.city else "boxes (paper workload)"
    print(f"workload: {name}: {scene.n_triangles} triangles, {path.n_frames} frames at "
          f"{path.resolution[0]}x{path.resolution[1]}")
    print(f"points: {n} (paper, boxes: ~720k)")
    print(f"acquisition: {rep.seconds['acquire']:.2f} s" + ("  (target <= 5 s)" if not args.city else ""))
    if "colour" in rep.seconds:
        print(f"colouring: {rep.seconds['colour']:.2f} s ({rep.colour.elements} elements, {rep.colour.status})")
    print(f"whole preprocess: {total:.2f} s" + ("  (target <= 20 s)" if not args.city else "  (target <= 600 s)"))
    print(f"point columns on disk: {size_points / max(n, 1):.1f} B/point (target <= 32); "
          + ", ".join(f"{k} {v / max(n, 1):.1f}" for k, v in per_col))
    print(f"colour columns: {size_colour / max(n, 1):.1f} B/point; database file: {rep.size_bytes / max(n, 1):.1f} "
          f"B/point ({rep.size_bytes / 1e6:.1f} MB)")
    print(f"peak memory (max RSS): {peak:.0f} MiB" + ("  (target <= 4096)" if args.city else ""))


if __name__ == "__main__":
    sys.exit(main())
