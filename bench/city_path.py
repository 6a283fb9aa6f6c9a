"""The Den Haag street path of the benchmarks (bench/paper.py's real city,
bench/preprocess.py --city): `skypoint path` (skypoint/camera/street.py) on
Den Haag's buildings and terrain, plus ID-buffer pictures of a few frames to
check what it sees. Writes bench/results/city-path.json (frames, street
length, what the checked frames show).

    python bench/city_path.py --out city_path.json [--frames 300] [--resolution 1280 720] [--check DIR]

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="path JSON to write")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--resolution", type=int, nargs=2, default=(1280, 720))
    ap.add_argument("--check", type=Path, help="write ID buffers of a few frames here")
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
    write_result("city-path", figures, machine_info=info)


if __name__ == "__main__":
    sys.exit(main())
