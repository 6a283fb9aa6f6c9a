"""Two variants of the point renderer, timed in one process, interleaved.

On a shared machine two runs of one version differ in fps more than most
single changes do. Here both variants draw the same cloud, path and sky in
turns (the order swapped every round), so the load hits both alike; run A
against A first to see the noise floor (two renderers in one process also
run slower than one alone). A variant is a JSON object of extra shader
defines (for an #if in shaders/points_*.glsl), module constants of
skypoint.gl.point_renderers.base (LOCAL, PER_THREAD, MEDIUM_PX, LOD_POINTS_PER_PIXEL),
the surface point LOD counts (bench/point_lod.py's --area: shipped,
footprints, surfels) and the point method ("method": compute, the default
here, for the shader defines; cpu; points):

    python bench/playback_ab.py --b '{"consts": {"PER_THREAD": 4}}'
    python bench/playback_ab.py --b '{"defines": {"MY_SWITCH": 1}}' [--db DB]
    python bench/playback_ab.py --b '{"area": "surfels"}'
    python bench/playback_ab.py --b '{"method": "cpu"}'

Measures each variant's fps over --rounds passes of the path, the ratio B/A,
and the mean 8-bit difference of their images (0: the same frames).
Writes bench/results/playback-ab.json.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from _common import machine, playback_workload, surface_estimates, write_result

#: The module constants a variant may set (read per frame or per program).
CONSTANTS = ("LOCAL", "PER_THREAD", "MEDIUM_PX", "LOD_POINTS_PER_PIXEL")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", default="{}", help="variant A (JSON; default: as shipped)")
    ap.add_argument("--b", default="{}", help="variant B (JSON)")
    ap.add_argument("--points", type=int, default=0, help="as bench/playback.py's (0: the whole path)")
    ap.add_argument("--db", type=Path, help="a database instead of the boxes playback workload")
    ap.add_argument("--rounds", type=int, default=6, help="passes of the path per variant")
    args = ap.parse_args()
    import skypoint.gl.point_renderers.base as P
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.gl.context import shared_context
    from skypoint.render.export import path_exposure
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View

    variants = {"A": json.loads(args.a), "B": json.loads(args.b)}
    for v in variants.values():
        unknown = set(v.get("consts", {})) - set(CONSTANTS)
        if unknown:
            sys.exit(f"unknown constants {sorted(unknown)}; valid: {', '.join(CONSTANTS)}")
        if v.get("area", "shipped") not in ("shipped", "footprints", "surfels"):
            sys.exit(f"unknown area {v['area']!r}; valid: shipped, footprints, surfels")
    shipped = {name: getattr(P, name) for name in CONSTANTS}

    def use(name: str) -> None:
        for key, value in {**shipped, **variants[name].get("consts", {})}.items():
            setattr(P, key, value)

    info = machine()
    if args.db is None:
        source = playback_workload(args.points)
    else:
        from skypoint.render.export import open_source

        source = open_source(args.db)
    path = source.path
    renderers = {}
    for name, v in variants.items():
        use(name)
        r = make_point_renderer(shared_context(), source.cloud, path.resolution, sky_map(source.sky),
                                v.get("method", "compute"))
        base, extra = r._defines, v.get("defines", {})
        r._defines = lambda display, base=base, extra=extra: {**base(display), **extra}
        if "area" in v:
            r._chunk_area, r._chunk_axis_area = surface_estimates(source.cloud)[v["area"]]
        renderers[name] = r
    k = path_exposure(source.sky, source.cloud)
    views = [View.from_path(path, f) for f in range(path.n_frames)]
    images = {}
    for name, r in renderers.items():
        use(name)
        images[name] = [r.render_srgb(v, k) for v in views[::5]]   # compiles, warms up
    seconds = dict.fromkeys(renderers, 0.0)
    load0 = os.getloadavg()[0]
    for i in range(args.rounds):
        for name in ("A", "B") if i % 2 == 0 else ("B", "A"):
            use(name)
            t = time.perf_counter()
            for v in views:
                renderers[name].render_srgb(v, k)
            seconds[name] += time.perf_counter() - t
    frames = args.rounds * len(views)
    diff = np.mean([np.abs(a.astype(int) - b.astype(int)).mean() for a, b in zip(images["A"], images["B"])])
    print(f"A {frames / seconds['A']:.1f} fps, B {frames / seconds['B']:.1f} fps, B/A {seconds['A'] / seconds['B']:.3f}"
          f" | mean 8-bit difference {diff:.4f} | {frames} frames each | load {load0:.1f} -> {os.getloadavg()[0]:.1f}")
    for r in renderers.values():
        r.release()
    write_result("playback-ab", {"variants": variants, "frames": frames, "fps_a": frames / seconds["A"],
                                 "fps_b": frames / seconds["B"], "ratio_b_a": seconds["A"] / seconds["B"],
                                 "mean_diff_8bit": float(diff), "load_average": [load0, os.getloadavg()[0]]},
                 machine_info=info)


if __name__ == "__main__":
    main()
