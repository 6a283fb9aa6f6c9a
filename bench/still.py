"""The paper's still experiment (§5): 300k-triangle boxes, 471 sky elements,
512x512, two shadow-map regions; the full image against the LOD image.

Prints seconds for each, the speed-up and the mean 8-bit difference beside the
paper's figures (107.2 s vs 69.8 s, 1.5x, mean difference 7.2); then the same
frame with LOD per pixel sample (each pixel a database-like point, alpha M_p /
d_p^2 = 1) at the default mu, the residual sampled per pixel; then the same
with the residual's shadowing pooled over K x K pixels of one plane
(`skypoint render --lod-granularity pixel --lod-pool K`,
skypoint/light/still_pooled.py): the still LOD of issue 7's target (>= 3x at
<= 2/255). Every LOD image is measured against the same full image, in the
same run. --engine-full also times the full image through the illuminance
engine's own loop (the same image; what the still path cost before its
compiled loop). Sky rays are counted where the compiled loop casts them.
Each image is timed by the fastest of --repeat renders (default 3), the
images rendered in turn, so a shared machine's load weighs on all alike.
Run: python bench/still.py [--backend auto|gpu|raycast] [--triangles N] [--frame K] [--pool K]
     [--mu X] [--pixel-mu X] [--engine-full] [--repeat N] [--out DIR]
"""
from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

import numpy as np

from skypoint.render.still import render_frame
from skypoint.points.tonemap import exposure_for_sky, to_8bit
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky

#: The pooled still LOD's window (pixels a side).
POOL = 5


def _diff(a: np.ndarray, img, k: float) -> np.ndarray:
    return np.abs(a.astype(int) - to_8bit(img.linear, k).astype(int))


def compare(scene, sky, path, elements, frame: int, backend: str = "auto", mu: float | None = None,
            granularity: str = "polygon", pixel_mu: float | None = None, pool: int = POOL,
            engine_full: bool = False, repeat: int = 1) -> dict:
    """The full image against the LOD image of one frame, same exposure; "_images"
    holds both as sRGB uint8 (full, lod). Also the per-pixel LOD image at
    pixel_mu (default: the engine's, as for database points): still_pixel_*
    keys; and the same with the residual pooled over pool x pool pixels
    (raycast only): still_pool_* keys. Each image is rendered `repeat` times,
    the images in turn, and timed by its fastest render (the renders are
    deterministic: the same image each time), so a load that comes and goes
    on a shared machine weighs on every image alike. bench/paper.py calls this too."""
    from skypoint.backends import choose_backend, default_ambient
    from skypoint.light.lod import default_mu

    k = exposure_for_sky(sky)
    raycast = choose_backend(backend) == "raycast"
    if pixel_mu is None:
        pixel_mu = default_mu(elements, sky.sun, "sampled" if raycast else default_ambient(backend))
    kinds = {"full": dict(lod=False), "lod": dict(lod=True, mu=mu, granularity=granularity),
             "pix": dict(lod=True, mu=pixel_mu, granularity="pixel")}
    if raycast and pool > 1:
        kinds["pooled"] = dict(lod=True, mu=pixel_mu, granularity="pixel", pool=pool)
    if engine_full:
        kinds["engine"] = dict(lod=False, fused=False)
    for kw in kinds.values():       # warm-up (compile, caches)
        render_frame(scene, sky, path, frame, elements=elements, backend=backend, **kw)
    images, best = {}, {}
    for _ in range(max(1, int(repeat))):
        for name, kw in kinds.items():
            images[name] = render_frame(scene, sky, path, frame, elements=elements, backend=backend, **kw)
            best[name] = min(best.get(name, np.inf), images[name].seconds["total"])
    full, lod, pix = images["full"], images["lod"], images["pix"]
    a, b = to_8bit(full.linear, k), to_8bit(lod.linear, k)
    diff, diff_pix = _diff(a, lod, k), _diff(a, pix, k)
    used = lod.elements_used[lod.elements_used > 0]
    t_full = best["full"]
    r = {"elements": len(elements), "still_full_s": t_full, "still_lod_s": best["lod"],
         "still_speedup": t_full / best["lod"],
         "still_mean_diff_8bit": float(diff.mean()), "still_max_diff_8bit": int(diff.max()),
         "still_mean_elements_lod": float(used.mean()) if used.size else 0.0, "still_frame": frame,
         "still_pixel_mu": float(pixel_mu), "still_pixel_lod_s": best["pix"],
         "still_pixel_speedup": t_full / best["pix"],
         "still_pixel_mean_diff_8bit": float(diff_pix.mean()),
         "still_pixel_p99_diff_8bit": float(np.percentile(diff_pix, 99)),
         "still_full_rays": full.sky_rays, "still_pixel_rays": pix.sky_rays,
         "backend": backend, "_images": (a, b)}
    r["still_repeat"] = max(1, int(repeat))
    if "pooled" in images:
        pooled = images["pooled"]
        d = _diff(a, pooled, k)
        r.update({"still_pool": pool, "still_pool_lod_s": best["pooled"],
                  "still_pool_speedup": t_full / best["pooled"],
                  "still_pool_mean_diff_8bit": float(d.mean()), "still_pool_p99_diff_8bit": float(np.percentile(d, 99)),
                  "still_pool_max_diff_8bit": int(d.max()), "still_pool_rays": pooled.sky_rays,
                  "still_pool_surface_s": pooled.seconds["surface"], "still_full_surface_s": full.seconds["surface"],
                  "_pooled": to_8bit(pooled.linear, k)})
    if engine_full:
        r.update({"still_engine_full_s": best["engine"],
                  "still_engine_full_mean_diff_8bit": float(_diff(a, images["engine"], k).mean())})
    return r


def run(backend: str, triangles: int, frame: int, out: Path | None, mu: float | None = None,
        granularity: str = "polygon", pixel_mu: float | None = None, pool: int = POOL,
        engine_full: bool = False, repeat: int = 1) -> dict:
    """compare() on the boxes sample with 471 elements; writes the images to `out`."""
    sample = boxes_sample(triangles)
    sky = sky_from_dict(tomllib.loads(sample.sky_toml))
    r = compare(sample.scene, sky, sample.path, split_sky(sky, elements=471), frame, backend, mu, granularity,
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
    r = run(args.backend, args.triangles, args.frame, args.out, args.mu, args.granularity, args.pixel_mu, args.pool,
            args.engine_full, args.repeat)
    print(f"still image, {args.triangles} triangles, {r['elements']} elements, 512x512, 2 regions, "
          f"backend {r['backend']}, LOD per {args.granularity}, mu {args.mu or 'default'}; "
          f"fastest of {r['still_repeat']} renders each")
    print(f"{'':24s} {'skypoint':>10s} {'paper':>8s}")
    print(f"{'full image (s)':24s} {r['still_full_s']:10.2f} {107.2:8.1f}")
    print(f"{'LOD image (s)':24s} {r['still_lod_s']:10.2f} {69.8:8.1f}")
    print(f"{'speed-up':24s} {r['still_speedup']:10.2f} {1.5:8.1f}")
    print(f"{'mean 8-bit difference':24s} {r['still_mean_diff_8bit']:10.3f} {7.2:8.1f}")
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
    print(f"load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main()
