"""Scene loading speed: the 300k-triangle boxes sample (written to OBJ) and
the real city models where present ($SKYPOINT_CITIES or shared/data/cities
beside the checkout). Measures seconds (best of 3 loads) and triangles per
second for each. Writes bench/results/scene-load.json.

Run: python bench/scene_load.py
"""
from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

from _common import cities_dir, machine, write_result
from skypoint.samples.boxes import boxes_sample
from skypoint.samples.writer import write_sample
from skypoint.scene import load_scene


def timed_load(paths: list[Path]) -> tuple[float, int]:
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(paths)
    return time.perf_counter() - t, scene.n_triangles


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    info = machine(gl=False)
    cities = cities_dir()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        write_sample(boxes_sample(300_000), tmp)
        cases = {"boxes (paper workload)": [Path(tmp) / "scene.obj"]}
        if cities.is_dir():
            cases["denhaag + terrain"] = [cities / "denhaag/denhaag.obj", cities / "denhaag/denhaag_terrain.obj"]
            cases["rotterdam"] = [cities / "rotterdam/rotterdam.obj"]
            cases["ingolstadt"] = [cities / "ingolstadt/ingolstadt.obj"]
        print(f"{'scene':26s} {'triangles':>10s} {'seconds':>8s} {'Mtri/s':>7s}")
        for name, paths in cases.items():
            seconds, n = min(timed_load(paths) for _ in range(3))
            print(f"{name:26s} {n:10d} {seconds:8.2f} {n / seconds / 1e6:7.2f}")
            rows.append({"scene": name, "triangles": n, "seconds": seconds, "mtri_per_s": n / seconds / 1e6})
    write_result("scene-load", {"scenes": rows}, machine_info=info)


if __name__ == "__main__":
    main()
