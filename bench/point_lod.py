"""What the point renderer's LOD leaves out and what that costs the image.
Per frame of a path: the points frustum culling keeps, the points LOD draws,
and against drawing every kept point the pixels whose coverage changed, the
mean 8-bit change, and the holes (mesh pixels no point covers) with and
without LOD. Writes bench/results/point-lod.json.

    python bench/point_lod.py [--db DB --scene SCENE.obj ...] [--frames 0,10,20,29]
                              [--area shipped|footprints|surfels] [--per-pixel 2.5]

Without --db: the boxes playback workload (the boxes path, points acquired
the paper's way). --area picks what LOD counts as a chunk's surface: the
renderer's rule (PointCloud.chunk_area), or the sum of the points'
footprints or of their surfels (2 ru rv) alone, the two estimates that rule
combines; --per-pixel the points drawn per pixel a chunk's surface can
cover (the renderer's LOD_POINTS_PER_PIXEL). A frame of more than
PACKED_MAX_SLOTS points is drawn by the two-pass fallback (printed), whose
ties at silhouettes differ.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from _common import machine, playback_workload, surface_estimates, write_result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", type=Path, help="database (default: the boxes playback workload)")
    ap.add_argument("--scene", type=Path, nargs="+", help="its scene files (with --db)")
    ap.add_argument("--frames", default="0,10,20,29")
    ap.add_argument("--area", default="shipped", choices=("shipped", "footprints", "surfels"))
    ap.add_argument("--per-pixel", type=float, default=None, help="LOD's points per pixel (default: the renderer's)")
    args = ap.parse_args()
    from skypoint.gl.context import shared_context
    from skypoint.gl.point_renderers import base, make_point_renderer
    from skypoint.points.pack import PACKED_MAX_SLOTS
    from skypoint.render.export import open_source, path_exposure
    from skypoint.points.sky import sky_map
    from skypoint.gl.mesh_ids import MeshIDRenderer
    from skypoint.camera.view import View
    from skypoint.geometry.frustum import visible_chunks
    from skypoint.points.tonemap import to_8bit
    from skypoint.scene import load_scene

    info = machine()
    if args.db is None:
        from skypoint.samples.boxes import boxes_sample

        source, scene, name = playback_workload(0), boxes_sample().scene, "boxes workload"
    else:
        if not args.scene:
            sys.exit("--db needs --scene (the database's scene files)")
        source, scene, name = open_source(args.db), load_scene(args.scene), str(args.db)
    cloud, path = source.cloud, source.path
    estimates = surface_estimates(cloud)
    if args.area not in estimates:
        sys.exit(f"--area {args.area}: the points have no surfels (no normals)")
    per_pixel = base.LOD_POINTS_PER_PIXEL if args.per_pixel is None else args.per_pixel
    ctx = shared_context()
    k = path_exposure(source.sky, cloud)
    r = make_point_renderer(ctx, cloud, path.resolution, sky_map(source.sky))
    r._chunk_area, r._chunk_axis_area = estimates[args.area]
    ids = MeshIDRenderer(ctx, scene, path.resolution)
    print(f"{name}: {cloud.n_points} points in {cloud.n_chunks} chunks, {path.n_frames} frames at "
          f"{path.resolution[0]}x{path.resolution[1]}; LOD by {args.area} "
          f"({per_pixel:g} points per pixel)")
    rows = []
    frames = [f for f in (int(v) for v in args.frames.split(",")) if f < path.n_frames]
    try:
        for f in frames:
            view = View.from_path(path, f)
            mesh = ids.render(view).triangle >= 0
            kept = int(cloud.chunk_counts[visible_chunks(cloud.chunk_bounds, view.view_projection())].sum())
            r.lod = None
            full = r.render(view, k)
            full_img = to_8bit(full.linear, k).astype(np.float64)
            r.lod = per_pixel
            lod = r.render(view, k)
            drawn = r.points_drawn
            lod_img = to_8bit(lod.linear, k).astype(np.float64)
            changed = float(((full.coverage > 0) != (lod.coverage > 0)).mean())
            delta = float(np.abs(full_img - lod_img).mean())
            holes = [float((mesh & (x.coverage == 0)).sum() / max(mesh.sum(), 1)) for x in (full, lod)]
            fallback = " (two-pass)" if kept > PACKED_MAX_SLOTS else ""
            rows.append((kept, drawn, changed, delta, *holes))
            print(f"  frame {f:3d}: kept {kept:8d}, LOD draws {drawn:8d} ({drawn / max(kept, 1):.2f}); coverage "
                  f"changed on {changed * 100:.4f} % of pixels, mean 8-bit change {delta:.4f}; holes "
                  f"{holes[0] * 100:.3f} % every point{fallback}, {holes[1] * 100:.3f} % with LOD")
    finally:
        r.release()
        ids.release()
    m = np.mean(rows, axis=0)
    print(f"  mean: kept {m[0]:.0f}, LOD draws {m[1]:.0f} ({m[1] / max(m[0], 1):.2f}); coverage changed "
          f"{m[2] * 100:.4f} %, 8-bit change {m[3]:.4f}; holes {m[4] * 100:.3f} % every point, "
          f"{m[5] * 100:.3f} % with LOD (worst frame {max(row[5] for row in rows) * 100:.3f} %)")
    keys = ("kept", "drawn", "coverage_changed", "mean_diff_8bit", "holes_all", "holes_lod")
    write_result("point-lod", {"workload": name, "area": args.area, "per_pixel": per_pixel,
                               "frames": [{"frame": f, **dict(zip(keys, row))} for f, row in zip(frames, rows)],
                               "mean": dict(zip(keys, m))}, machine_info=info)


if __name__ == "__main__":
    main()
