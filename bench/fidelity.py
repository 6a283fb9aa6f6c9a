"""How close point playback comes to a direct render of the same frame (the
target: mean |d| <= 2/255 after the common tone map, holes <= 0.5 %).

Builds the README demo's database (the townscape sample, 72 frames at
400x240, as scripts/demo.sh's `skypoint preprocess --max-splat-px 2` makes
it; cached under the system temp folder) or takes --db, renders frames with the point renderer (the export's
sRGB path) and with `skypoint render`'s direct renderer, and prints per
frame: the mean absolute 8-bit difference, the share of the mesh's pixels
the points leave empty, and how much of the difference lies on edges (pixels
within 1 px of a step of more than EDGE_STEP_8BIT in the direct render:
silhouettes and shadow edges, where surfels overhang by a pixel or two)
against the surfaces' interiors.

    python bench/fidelity.py [--db DB --scene SCENE.obj] [--frames 0,10,30,50,70] [--samples 1]
                             [--max-splat-px 8]

--max-splat-px N builds the demo database with `skypoint preprocess
--max-splat-px N` instead (cached per N; 8 is preprocess's default): surfels
reaching at most N px overhang silhouettes less, for more points.

Both renders carry one jittered ray per sky element: where a frame's points
were acquired from other eyes their surface samples differ from the direct
render's pixels and so does the noise (their interiors differ by about it;
frame 0 draws the points acquired from its own pixels). --samples N renders
the direct image with N rays per element, nearer the light itself.
Writes bench/results/fidelity.json.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from _common import machine, write_result

#: A step between neighbouring pixels of the direct render larger than this
#: (any channel, 8-bit) marks an edge: a silhouette or a shadow boundary.
EDGE_STEP_8BIT = 24


def demo_database(max_splat_px: int | None = None) -> tuple[Path, Path]:
    """(database, scene.obj) of the README demo, made once and cached
    (with `--max-splat-px max_splat_px` when given)."""
    d = Path(tempfile.gettempdir()) / "skypoint_bench_fidelity"
    town = d / "townscape"
    from skypoint import defaults

    # one per acquisition rule: the reach and the surfels' elongation cap
    db = d / (("townscape" if max_splat_px is None else f"townscape_splat{max_splat_px}")
              + f"_e{defaults.ACQUIRE.surfel_max_elongation:g}.db")
    if not db.exists():
        sp = [sys.executable, "-m", "skypoint"]
        if not (town / "scene.obj").exists():
            subprocess.run(sp + ["sample", "townscape", "--out", str(town)], check=True)
        extra = [] if max_splat_px is None else ["--max-splat-px", str(max_splat_px)]
        subprocess.run(sp + ["preprocess", str(town / "scene.obj"), "--path", str(town / "path.json"), "--sky",
                             str(town / "sky.toml"), "--db", str(db) + ".part", "--quiet"] + extra, check=True)
        Path(str(db) + ".part").rename(db)
    return db, town / "scene.obj"


def edge_mask(img: np.ndarray) -> np.ndarray:
    """(h, w) bool: pixels within 1 px of a step > EDGE_STEP_8BIT in img (h, w, 3) uint8."""
    a = img.astype(np.int16)
    step = np.zeros(a.shape[:2], bool)
    dx = np.abs(np.diff(a, axis=1)).max(axis=2) > EDGE_STEP_8BIT
    dy = np.abs(np.diff(a, axis=0)).max(axis=2) > EDGE_STEP_8BIT
    step[:, 1:] |= dx
    step[:, :-1] |= dx
    step[1:, :] |= dy
    step[:-1, :] |= dy
    grown = step.copy()
    grown[1:, :] |= step[:-1, :]
    grown[:-1, :] |= step[1:, :]
    grown[:, 1:] |= step[:, :-1]
    grown[:, :-1] |= step[:, 1:]
    return grown


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", type=Path, help="database (default: the README demo's, built once)")
    ap.add_argument("--scene", type=Path, nargs="+", help="its scene files (with --db)")
    ap.add_argument("--frames", default="0,10,30,50,70")
    ap.add_argument("--samples", type=int, default=1, help="rays per sky element of the direct render")
    ap.add_argument("--max-splat-px", type=int, default=2,
                    help="build the demo database with this --max-splat-px (without --db; the demo's 2)")
    args = ap.parse_args()
    info = machine()
    from skypoint.gl.context import shared_context
    from skypoint.render.export import open_source, path_exposure
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View
    from skypoint.render.still import render_frame
    from skypoint.points.tonemap import to_8bit
    from skypoint.scene import load_scene

    if args.db is None:
        db, scene_file = demo_database(args.max_splat_px)
        scenes = [scene_file]
    else:
        db, scenes = args.db, args.scene
    src = open_source(db)
    scene = load_scene(scenes)
    k = path_exposure(src.sky, src.cloud)
    frames = [f for f in (int(v) for v in args.frames.split(",")) if f < src.path.n_frames]
    renderer = make_point_renderer(shared_context(), src.cloud, src.path.resolution, sky_map(src.sky))
    w, h = src.path.resolution
    print(f"{db}: {src.cloud.n_points} points, {src.path.n_frames} frames at {w}x{h}")
    rows = []
    try:
        for f in frames:
            view = View.from_path(src.path, f)
            points = renderer.render_srgb(view, k)
            cover = renderer.render(view, k).coverage
            still = render_frame(scene, src.sky, src.path, f, samples=args.samples)
            direct = to_8bit(still.linear, k)
            diff = np.abs(points.astype(np.float64) - direct).mean(axis=2)
            edges = edge_mask(direct)
            mesh = np.isfinite(still.lux)
            holes = float((mesh & (cover == 0)).mean())
            rows.append((diff.mean(), holes, edges.mean(), diff[edges].sum() / diff.size, diff[~edges].mean()))
            print(f"  frame {f:3d}: mean |d| {diff.mean():5.2f}/255, holes {holes * 100:.2f} % | edges "
                  f"{edges.mean() * 100:4.1f} % of pixels carry {diff[edges].sum() / diff.size:5.2f}/255 of it, "
                  f"interiors {diff[~edges].mean():5.2f}/255 each")
    finally:
        renderer.release()
    m = np.mean(rows, axis=0)
    print(f"  mean over the frames: {m[0]:.2f}/255 (edges {m[3]:.2f}, interiors {m[4]:.2f}), holes {m[1] * 100:.2f} %")
    keys = ("mean_diff_8bit", "holes", "edge_share", "edge_diff_8bit", "interior_diff_8bit")
    write_result("fidelity", {"db": "demo" if args.db is None else str(db), "points": src.cloud.n_points,
                              "max_splat_px": args.max_splat_px if args.db is None else None,
                              "samples": args.samples,
                              "frames": [{"frame": f, **dict(zip(keys, row))} for f, row in zip(frames, rows)],
                              "mean": dict(zip(keys, m))}, machine_info=info)


if __name__ == "__main__":
    main()
