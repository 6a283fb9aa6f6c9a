"""The held-out check of bench/illuminance.py --heldout: each backend's sky
illuminance against Radiance on random boxes it was not tuned on, by cause,
and the sun's lit/shadow disagreement with exact rays.

Skies: CIE 1 (overcast) and CIE 12 (clear, the sun at 40 deg altitude);
Radiance computes the direct sky only on black geometry (rtrace -ab 1,
-ad `ad` stratified rays), the sun is compared with the raycast backend's
exact sun ray. Points where Radiance finds under 10 lux have no relative error.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from skypoint.backends import IlluminanceEngine
from skypoint.light.raycast import offset_origins
from skypoint.sky import split_sky
from skypoint.samples.heldout import error_by_cause, heldout, skies
from skypoint.testing.radiance import RTRACE_OPTIONS, rtrace_illuminance, write_black_mesh

def sun_edge(scene, sun, points, normals, angle: float) -> np.ndarray:
    """(N,) bool: the exact sun visibility changes when the sun moves `angle`
    rad four ways (the point is within that angle of a shadow edge)."""
    from skypoint.light.rays import ray_caster

    rv = ray_caster(scene)
    o = offset_origins(points, normals.astype(np.float32))
    lit = normals @ sun.direction > 0
    basis = np.linalg.svd(sun.direction[None])[2][1:]
    base = rv.sun(o, sun.direction, lit)
    out = np.zeros(len(points), bool)
    for a in (basis[0], -basis[0], basis[1], -basis[1]):
        d = sun.direction + a * angle
        out |= rv.sun(o, d / np.linalg.norm(d), lit) != base
    return out


def run_heldout(n_boxes: int, n_points: int, configs: dict[str, dict], ad: int = 8192, elements: int = 471,
                log=print) -> dict:
    """Errors by backend configuration (name -> IlluminanceEngine options), sky and cause."""
    sk = skies()
    t = time.perf_counter()
    h = heldout(n_boxes, n_points, elements=split_sky(sk["clear"][0], elements=elements))
    log(f"held-out scene: {n_boxes} boxes, {h.scene.n_triangles} triangles, {len(h.points)} points "
        f"({', '.join(f'{k} {int(v.sum())}' for k, v in h.causes.items())}); {time.perf_counter() - t:.1f} s")
    options = list(RTRACE_OPTIONS)
    options[options.index("-ad") + 1] = str(ad)
    rad = {}
    with tempfile.TemporaryDirectory() as tmp:
        mesh = write_black_mesh(h.scene.vertices, h.scene.triangles, Path(tmp) / "boxes.rad")
        # rays from where skypoint's own rays start (its normal offset)
        origins = offset_origins(h.points, h.normals.astype(np.float32)).astype(np.float64)
        for name, (sky, _) in sk.items():
            t = time.perf_counter()
            rad[name] = rtrace_illuminance(sky, origins, h.normals, octree_extra_files=[mesh], options=options)
            log(f"Radiance, {name} sky: {time.perf_counter() - t:.1f} s (-ad {ad})")
    sun = sk["clear"][1]
    causes = dict(h.causes)
    sun_causes = {"grazing": np.abs(h.normals @ sun.direction) < 0.2,
                  "shadow_edge": sun_edge(h.scene, sun, h.points, h.normals, np.radians(0.5)),
                  "near_geometry": h.causes["near_geometry"]}
    out = {"workload": {"boxes": n_boxes, "triangles": h.scene.n_triangles, "points": len(h.points),
                        "elements": elements, "radiance_ad": ad,
                        "labels": {k: int(v.sum()) for k, v in causes.items()}},
           "configs": {}}
    exact_sun = None
    for cname, cfg in configs.items():
        row = {"options": cfg}
        for sname, (sky, s) in sk.items():
            el = split_sky(sky, elements=elements)
            eng = IlluminanceEngine(h.scene, el, s, **cfg)
            t = time.perf_counter()
            r = eng.evaluate(h.points, h.normals)
            seconds = time.perf_counter() - t
            texel = getattr(eng.visibility, "texel_sizes", None)
            eng.close()
            ok = rad[sname] > 10.0
            rel = np.abs(r.sky_lux - rad[sname])[ok] / rad[sname][ok]
            table = error_by_cause(rel, {k: v[ok] for k, v in causes.items()})
            row[sname] = {"seconds": seconds, "by_cause": table}
            if texel:
                row[sname]["texel_median_m"] = float(np.median(texel))
                row[sname]["shadow_maps"] = len(texel)
            log(f"[{cname}] {sname}: {seconds:.1f} s | " + " | ".join(
                f"{k} {v['median'] * 100:.2f} / {v['p95'] * 100:.1f} %" for k, v in table.items())
                + (f" | texels median {np.median(texel) * 100:.1f} cm" if texel else ""))
            if s is not None:
                lit = r.sun_lux > 0
                if exact_sun is None:
                    exact_sun = IlluminanceEngine(h.scene, el, s, backend="raycast").evaluate(
                        h.points, h.normals).sun_lux > 0
                wrong = lit != exact_sun
                row["sun_disagreement"] = {"all": float(wrong.mean()),
                                           **{k: float(wrong[m].mean()) for k, m in sun_causes.items() if m.any()}}
                log(f"[{cname}] sun lit/shadow disagreement with exact rays: {wrong.mean() * 100:.2f} % of points ("
                    + ", ".join(f"{k} {wrong[m].mean() * 100:.1f} % of {int(m.sum())}"
                                for k, m in sun_causes.items() if m.any()) + ")")
        out["configs"][cname] = row
    return out
