"""Benchmark of issue 4: sky + sun illuminance on the boxes sample.

    python bench/illuminance.py [--triangles 300000] [--stride 3] [--backends raycast,gpu]

Points: every `stride`-th pixel of the 30 frames of the sample's path, cast
with Embree (stride 3: ~700k points on visible surfaces, the paper's count),
with LOD inputs as the database would store them (1-pixel footprints).
Prints, per backend, seconds with LOD off and on, points x elements per
second, the LOD speed-up and error (mean |dE|/E against LOD off, and the mean
8-bit difference of a white surface under the one exposure rule), and the
GPU's shadow-map texel sizes. Ratios are measured in the same run.
"""
from __future__ import annotations

import argparse
import time
import tomllib

import numpy as np

from skypoint.light.illuminance import IlluminanceEngine
from skypoint.light.viewpoints import points_from_path
from skypoint.render.tonemap import auto_exposure, linear_to_srgb, tone_map
from skypoint.samples.boxes import boxes_sample
from skypoint.sky import sky_from_dict, split_sky


def eight_bit(lux: np.ndarray, k: float) -> np.ndarray:
    """8-bit sRGB of a white Lambertian surface under `lux` (luminance lux/pi)."""
    return np.round(linear_to_srgb(tone_map((lux / np.pi)[:, None], k))[:, 0] * 255.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=300_000)
    ap.add_argument("--stride", type=int, default=3)
    ap.add_argument("--elements", type=int, default=471)
    ap.add_argument("--backends", default="raycast,gpu")
    ap.add_argument("--limit", type=int, default=0, help="use only the first N points (0: all)")
    args = ap.parse_args()

    s = boxes_sample(args.triangles)
    sky = sky_from_dict(tomllib.loads(s.sky_toml))
    el = split_sky(sky, elements=args.elements)
    t = time.perf_counter()
    vp = points_from_path(s.scene, s.path, stride=args.stride)
    pts, nrm, lod = vp.points, vp.normals, vp.lod
    if args.limit:
        from skypoint.light.result import LodInputs
        pts, nrm = pts[:args.limit], nrm[:args.limit]
        lod = LodInputs(lod.distance[:args.limit], lod.footprint[:args.limit], lod.cos_view[:args.limit])
    print(f"scene: {s.scene.n_triangles} triangles, {len(el)} elements, {len(pts)} points "
          f"({time.perf_counter() - t:.1f} s to cast them)")
    k = auto_exposure(sky.horizontal_illuminance, sky.sun.direct_normal_illuminance, sky.sun.altitude_deg)
    results = {}
    for backend in args.backends.split(","):
        t = time.perf_counter()
        eng = IlluminanceEngine(s.scene, el, sky.sun, backend=backend)
        setup = time.perf_counter() - t
        t = time.perf_counter()
        off = eng.evaluate(pts, nrm)
        t_off = time.perf_counter() - t
        t = time.perf_counter()
        on = eng.evaluate(pts, nrm, lod)
        t_on = time.perf_counter() - t
        pairs_off = float(off.elements_used.sum())
        rel = np.abs(on.sky_lux - off.sky_lux) / np.maximum(off.sky_lux, 1e-9)
        d8 = np.abs(eight_bit(on.sky_lux + on.sun_lux, k) - eight_bit(off.sky_lux + off.sun_lux, k))
        print(f"[{backend}] setup {setup:.2f} s | LOD off {t_off:.2f} s ({pairs_off / t_off / 1e6:.2f} M point-elements/s,"
              f" {off.elements_used.mean():.0f} elements/point) | LOD on {t_on:.2f} s"
              f" ({on.elements_used.mean():.0f} elements/point) | speed-up {t_off / t_on:.2f}x |"
              f" LOD error mean {rel.mean() * 100:.3f} % (max {rel.max() * 100:.1f} %),"
              f" 8-bit white-surface diff mean {d8.mean():.3f} (max {d8.max():.0f})")
        if backend == "gpu":
            tex = np.asarray(eng.visibility.texel_sizes)
            print(f"[gpu] sky shadow-map texels: median {np.median(tex) * 100:.1f} cm,"
                  f" 90th percentile {np.percentile(tex, 90) * 100:.1f} cm over {len(tex)} maps")
        eng.close()
        results[backend] = (t_off, off)
    if len(results) == 2:
        (ta, a), (tb, b) = results.values()
        rel = np.abs(a.sky_lux - b.sky_lux) / np.maximum(a.sky_lux, 1e-9)
        print(f"raycast/gpu time ratio (LOD off) {ta / tb:.2f}; sky median |d|/E {np.median(rel) * 100:.2f} %;"
              f" sun lit/shadowed agreement {np.mean((a.sun_lux > 0) == (b.sun_lux > 0)) * 100:.2f} %")


if __name__ == "__main__":
    main()
