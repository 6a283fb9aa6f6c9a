"""The paper's still experiment (§5): 300k-triangle boxes, 471 sky elements,
512x512, two shadow-map regions; the full image against the LOD image.

Prints seconds for each, the speed-up and the mean 8-bit difference beside the
paper's figures (107.2 s vs 69.8 s, 1.5x, mean difference 7.2), then the same
frame with LOD per pixel sample (each pixel a database-like point, alpha M_p /
d_p^2 = 1) at the default mu, measured against the same full image.
Run: python bench/still.py [--backend auto|gpu|raycast] [--triangles N] [--frame K] [--out DIR]
"""
from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

import numpy as np

from skypoint.render.still import render_frame
from skypoint.render.tonemap import exposure_for_sky, to_8bit
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky


def compare(scene, sky, path, elements, frame: int, backend: str = "auto", mu: float | None = None,
            granularity: str = "polygon", pixel_mu: float | None = None) -> dict:
    """The full image against the LOD image of one frame, same exposure; "_images"
    holds both as sRGB uint8 (full, lod). Also the per-pixel LOD image at
    pixel_mu (default: the engine's, as for database points): still_pixel_* keys.
    bench/paper.py calls this too."""
    k = exposure_for_sky(sky)
    render_frame(scene, sky, path, frame, lod=True, elements=elements, backend=backend)  # warm-up (compile, BVH)
    full = render_frame(scene, sky, path, frame, lod=False, elements=elements, backend=backend)
    lod = render_frame(scene, sky, path, frame, lod=True, elements=elements, backend=backend, mu=mu,
                       granularity=granularity)
    if pixel_mu is None:
        from skypoint.light.illuminance import default_ambient
        from skypoint.light.lod import default_mu

        pixel_mu = default_mu(elements, sky.sun, default_ambient(backend))
    pix = render_frame(scene, sky, path, frame, lod=True, elements=elements, backend=backend, mu=pixel_mu,
                       granularity="pixel")
    a, b, c = to_8bit(full.linear, k), to_8bit(lod.linear, k), to_8bit(pix.linear, k)
    diff = np.abs(a.astype(int) - b.astype(int))
    diff_pix = np.abs(a.astype(int) - c.astype(int))
    used = lod.elements_used[lod.elements_used > 0]
    return {"elements": len(elements), "still_full_s": full.seconds["total"], "still_lod_s": lod.seconds["total"],
            "still_speedup": full.seconds["total"] / lod.seconds["total"],
            "still_mean_diff_8bit": float(diff.mean()), "still_max_diff_8bit": int(diff.max()),
            "still_mean_elements_lod": float(used.mean()) if used.size else 0.0, "still_frame": frame,
            "still_pixel_mu": float(pixel_mu), "still_pixel_lod_s": pix.seconds["total"],
            "still_pixel_speedup": full.seconds["total"] / pix.seconds["total"],
            "still_pixel_mean_diff_8bit": float(diff_pix.mean()),
            "still_pixel_p99_diff_8bit": float(np.percentile(diff_pix, 99)),
            "backend": backend, "_images": (a, b)}


def run(backend: str, triangles: int, frame: int, out: Path | None, mu: float | None = None,
        granularity: str = "polygon") -> dict:
    """compare() on the boxes sample with 471 elements; writes the two images to `out`."""
    sample = boxes_sample(triangles)
    sky = sky_from_dict(tomllib.loads(sample.sky_toml))
    r = compare(sample.scene, sky, sample.path, split_sky(sky, elements=471), frame, backend, mu, granularity)
    a, b = r.pop("_images")
    if out is not None:
        from PIL import Image

        out.mkdir(parents=True, exist_ok=True)
        Image.fromarray(a).save(out / "still_full.png")
        Image.fromarray(b).save(out / "still_lod.png")
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--triangles", type=int, default=300_000)
    ap.add_argument("--frame", type=int, default=15)
    ap.add_argument("--mu", type=float, default=None)
    ap.add_argument("--granularity", default="polygon", choices=["polygon", "pixel"],
                    help="LOD per polygon (the paper) or per pixel sample")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    r = run(args.backend, args.triangles, args.frame, args.out, args.mu, args.granularity)
    print(f"still image, {args.triangles} triangles, {r['elements']} elements, 512x512, 2 regions, "
          f"backend {r['backend']}, LOD per {args.granularity}, mu {args.mu or 'default'}")
    print(f"{'':24s} {'skypoint':>10s} {'paper':>8s}")
    print(f"{'full image (s)':24s} {r['still_full_s']:10.2f} {107.2:8.1f}")
    print(f"{'LOD image (s)':24s} {r['still_lod_s']:10.2f} {69.8:8.1f}")
    print(f"{'speed-up':24s} {r['still_speedup']:10.2f} {1.5:8.1f}")
    print(f"{'mean 8-bit difference':24s} {r['still_mean_diff_8bit']:10.3f} {7.2:8.1f}")
    print(f"{'max 8-bit difference':24s} {r['still_max_diff_8bit']:10d}")
    print(f"{'mean elements (LOD)':24s} {r['still_mean_elements_lod']:10.1f}")
    print(f"per-pixel LOD, mu {r['still_pixel_mu']:.0f} lux px: {r['still_pixel_lod_s']:.2f} s, speed-up"
          f" {r['still_pixel_speedup']:.2f}x, mean 8-bit difference {r['still_pixel_mean_diff_8bit']:.3f}"
          f" (99th percentile {r['still_pixel_p99_diff_8bit']:.0f}) | load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
