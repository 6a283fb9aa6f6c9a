"""The Den Haag street path of the benchmarks (bench/paper.py's real city,
bench/preprocess.py --city): `skypoint path` (skypoint/camera/street.py) on
Den Haag's buildings and terrain, plus ID-buffer pictures of a few frames to
check what it sees; and the street figures of the three cities without
terrain (Ingolstadt, Den Haag, Rotterdam: `skypoint path` with its ground
TIN): share of frames in a street canyon (walls within 25 m left and
right of the view), the nearest wall straight ahead, the eye's height over
the ground, the view's angle off the path's tangent, seconds. Writes
bench/results/city-path.json (frames, street length, what the checked
frames show, "cities").

    python bench/city_path.py --out city_path.json [--frames 300] [--resolution 1280 720] [--check DIR]
                              [--city-frames 120]

writes the path JSON (for `skypoint render`, `skypoint preprocess`,
`bench/paper.py --path`); --check writes a few frames' ID buffers as PNG.
The same path, without the pictures:

    skypoint path ../shared/data/cities/denhaag/denhaag.obj \
        --terrain ../shared/data/cities/denhaag/denhaag_terrain.obj --out city_path.json --frames 30 --resolution 512 512
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from _common import denhaag_workload, machine, write_result


def check_frames(scene, path, out: Path, frames: tuple[int, ...] | None = None) -> list[dict]:
    """ID buffers of a few frames as PNG (false colour) and what they show:
    share of pixels with geometry, nearest depth (m). Default: five frames
    evenly spread over the path."""
    from PIL import Image

    from skypoint.preprocess.acquire import Acquirer

    if frames is None:
        frames = tuple(int(k) for k in np.unique(np.linspace(0, path.n_frames - 1, 5).astype(int)))

    out.mkdir(parents=True, exist_ok=True)
    acq = Acquirer(scene, path)
    rows = []
    try:
        for k in frames:
            ids = acq.render_ids(k, cover=False)
            z_ndc = 2.0 * acq.depth().astype(np.float64) - 1.0
            n, f = path.near, path.far
            depth = 2 * n * f / (f + n - z_ndc * (f - n))
            rgb = np.stack([(ids * 97) % 251, (ids * 57) % 241, (ids * 31) % 239], axis=-1).astype(np.uint8)
            rgb[ids == 0] = (135, 180, 230)
            Image.fromarray(rgb).save(out / f"ids_{k:03d}.png")
            rows.append({"frame": k, "geometry": float((ids > 0).mean()),
                         "nearest_m": float(depth[ids > 0].min()) if (ids > 0).any() else None})
    finally:
        acq.release()
    return rows


CITY_NAMES = ("ingolstadt", "denhaag", "rotterdam")


def street_figures(buildings, street) -> dict:
    """The share of frames in a street canyon, the nearest forward hit, the eye
    height over the ground TIN and the view's angle off the path's tangent
    (skypoint.testing.streets.street_figures, summarised)."""
    from skypoint.testing import streets

    f = streets.street_figures(buildings, street)
    forward, height = f["forward"], f["height"]
    finite = np.isfinite(forward)
    return {"canyon_share": float(f["canyon"].mean()), "forward_wall_min_m": float(forward.min()),
            "forward_wall_median_m": float(np.median(forward[finite])) if finite.any() else None,
            "eye_height_min_m": float(height.min()), "eye_height_max_m": float(height.max()),
            "view_off_tangent_max_deg": float(f["angle"].max())}


def city_streets(frames: int, resolution=(64, 48)) -> dict:
    """street_figures of each city's `skypoint path` (no terrain), with
    frames, street length, ground TIN triangles and seconds."""
    import time

    from _common import cities_dir

    from skypoint.camera.street import street_path
    from skypoint.scene import load_scene

    out = {}
    for name in CITY_NAMES:
        buildings = load_scene([cities_dir() / name / f"{name}.obj"])
        t0 = time.perf_counter()
        street = street_path(buildings, frames=frames, resolution=resolution)
        seconds = time.perf_counter() - t0
        row = {"frames": frames, "street_m": street.length, "seconds": seconds,
               "ground_triangles": street.ground.n_triangles if street.ground is not None else 0}
        row.update(street_figures(buildings, street))
        out[name] = row
        print(name, {k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="path JSON to write")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--resolution", type=int, nargs=2, default=(1280, 720))
    ap.add_argument("--check", type=Path, help="write ID buffers of a few frames here")
    ap.add_argument("--city-frames", type=int, default=120, help="frames of each city's street path")
    args = ap.parse_args()
    info = machine()
    scene, path, _ = denhaag_workload(args.frames, tuple(args.resolution))
    args.out.write_text(json.dumps(path.to_world(scene.origin).to_json(), indent=1))     # world coordinates
    length = float(np.linalg.norm(np.diff(path.eyes, axis=0), axis=1).sum())
    print(f"{args.out}: {path.n_frames} frames, {length:.0f} m of street")
    figures = {"frames": path.n_frames, "resolution": list(path.resolution), "street_m": length}
    if args.check:
        figures["checked"] = check_frames(scene, path, args.check)
        for row in figures["checked"]:
            print(row)
    figures["cities"] = city_streets(args.city_frames)
    write_result("city-path", figures, machine_info=info)


if __name__ == "__main__":
    sys.exit(main())
