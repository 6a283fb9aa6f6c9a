"""The paper's still experiment (§5): 300k-triangle boxes, 471 sky elements,
512x512, two shadow-map regions; the full image against the LOD image.

Measures seconds for each, the speed-up and the mean 8-bit difference (printed
beside the paper's figures); then the same frame with LOD per pixel sample
(each pixel a database-like point) at the default mu, the residual sampled per
pixel; then the same with the residual's shadowing pooled over K x K pixels of
one plane (`skypoint render --lod-granularity pixel --lod-pool K`). Every LOD
image is measured against the same full image, in the same run. --engine-full
also times the full image through the illuminance engine's own loop (the same
image). Sky rays are counted where the compiled loop casts them. Each image is
timed by the fastest of --repeat renders, the images rendered in turn, so a
shared machine's load weighs on all alike. Writes bench/results/still.json.

Run: python bench/still.py [--backend auto|gpu|raycast] [--triangles N] [--frame K] [--pool K]
     [--mu X] [--pixel-mu X] [--engine-full] [--repeat N] [--out DIR]
"""
from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

from _common import PAPER, POOL, machine, still_compare, write_result
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky

def run(backend: str, triangles: int, frame: int, out: Path | None, mu: float | None = None,
        granularity: str = "polygon", pixel_mu: float | None = None, pool: int = POOL,
        engine_full: bool = False, repeat: int = 1) -> dict:
    """still_compare() on the boxes sample with 471 elements; writes the images to `out`."""
    sample = boxes_sample(triangles)
    sky = sky_from_dict(tomllib.loads(sample.sky_toml))
    r = still_compare(sample.scene, sky, sample.path, split_sky(sky, elements=471), frame, backend, mu, granularity,
                pixel_mu, pool, engine_full, repeat)
    a, b = r.pop("_images")
    pooled = r.pop("_pooled", None)
    if out is not None:
        from PIL import Image

        out.mkdir(parents=True, exist_ok=True)
        Image.fromarray(a).save(out / "still_full.png")
        Image.fromarray(b).save(out / "still_lod.png")
        if pooled is not None:
            Image.fromarray(pooled).save(out / "still_lod_pooled.png")
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="auto")
    ap.add_argument("--triangles", type=int, default=300_000)
    ap.add_argument("--frame", type=int, default=15)
    ap.add_argument("--mu", type=float, default=None)
    ap.add_argument("--pixel-mu", type=float, default=None, help="mu of the per-pixel LOD images (lux x pixels)")
    ap.add_argument("--pool", type=int, default=POOL, help="window of the pooled residual (odd; 1: skip)")
    ap.add_argument("--granularity", default="polygon", choices=["polygon", "pixel"],
                    help="LOD per polygon (the paper) or per pixel sample")
    ap.add_argument("--engine-full", action="store_true", help="also time the full image through the engine's loop")
    ap.add_argument("--repeat", type=int, default=3, help="renders of each image, in turn; the fastest is timed")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    info = machine()
    r = run(args.backend, args.triangles, args.frame, args.out, args.mu, args.granularity, args.pixel_mu, args.pool,
            args.engine_full, args.repeat)
    print(f"still image, {args.triangles} triangles, {r['elements']} elements, 512x512, 2 regions, "
          f"backend {r['backend']}, LOD per {args.granularity}, mu {args.mu or 'default'}; "
          f"fastest of {r['still_repeat']} renders each")
    print(f"{'':24s} {'skypoint':>10s} {'paper':>8s}")
    print(f"{'full image (s)':24s} {r['still_full_s']:10.2f} {PAPER['still_full_s']:8.1f}")
    print(f"{'LOD image (s)':24s} {r['still_lod_s']:10.2f} {PAPER['still_lod_s']:8.1f}")
    print(f"{'speed-up':24s} {r['still_speedup']:10.2f} {PAPER['still_speedup']:8.1f}")
    print(f"{'mean 8-bit difference':24s} {r['still_mean_diff_8bit']:10.3f} {PAPER['still_mean_diff_8bit']:8.1f}")
    print(f"{'max 8-bit difference':24s} {r['still_max_diff_8bit']:10d}")
    print(f"{'mean elements (LOD)':24s} {r['still_mean_elements_lod']:10.1f}")

    def rays(key):
        n, full = r.get(key), r.get("still_full_rays")
        return f", {n / full:.1%} of the full image's sky rays" if n is not None and full else ""

    print(f"per-pixel LOD, mu {r['still_pixel_mu']:.0f} lux px: {r['still_pixel_lod_s']:.2f} s, speed-up"
          f" {r['still_pixel_speedup']:.2f}x, mean 8-bit difference {r['still_pixel_mean_diff_8bit']:.3f}"
          f" (99th percentile {r['still_pixel_p99_diff_8bit']:.0f}){rays('still_pixel_rays')}")
    if "still_pool" in r:
        p = r["still_pool"]
        print(f"per-pixel LOD, residual pooled {p}x{p} (--lod-pool {p}), mu {r['still_pixel_mu']:.0f} lux px: "
              f"{r['still_pool_lod_s']:.2f} s, speed-up {r['still_pool_speedup']:.2f}x, mean 8-bit difference "
              f"{r['still_pool_mean_diff_8bit']:.3f} (99th percentile {r['still_pool_p99_diff_8bit']:.0f}, "
              f"max {r['still_pool_max_diff_8bit']}){rays('still_pool_rays')}; surface stage "
              f"{r['still_pool_surface_s']:.2f} s of it")
    if "still_engine_full_s" in r:
        print(f"full image through the engine's loop: {r['still_engine_full_s']:.2f} s "
              f"({r['still_engine_full_s'] / r['still_full_s']:.2f}x the compiled still loop's), mean 8-bit "
              f"difference {r['still_engine_full_mean_diff_8bit']:.3f}")
    from skypoint.render.still import describe_lod, still_lod

    default = describe_lod(True, *still_lod(r["backend"]))
    pooled_ok = "still_pool_speedup" in r and r["still_pool_speedup"] > 1.0 and r["still_pool_mean_diff_8bit"] <= 0.5
    print(f"skypoint render's default LOD on this backend: {default}"
          + (f" (faster than the full image and within 0.5/255 of it here: {pooled_ok})" if "pooled" in default else ""))
    print(f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after")
    r["render_default_lod"] = default
    r.update({"triangles": args.triangles, "granularity": args.granularity, "mu": args.mu,
              "load_average": [load0, os.getloadavg()[0]]})
    write_result("still", r, machine_info=info)


if __name__ == "__main__":
    main()
