"""Scene loading speed: the 300k-triangle boxes sample and the real city models.

Prints seconds and triangles per second for each file; the target is seconds,
not minutes, for 300k triangles.  Run: python bench/scene_load.py
"""
from __future__ import annotations

import tempfile
import time
import warnings
from pathlib import Path

from skypoint.samples.boxes import boxes_sample
from skypoint.samples.writer import write_sample
from skypoint.scene import load_scene

CITIES = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "cities"


def timed_load(paths: list[Path]) -> tuple[float, int]:
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(paths)
    return time.perf_counter() - t, scene.n_triangles


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        write_sample(boxes_sample(300_000), tmp)
        cases = {"boxes (paper workload)": [Path(tmp) / "scene.obj"]}
        if CITIES.is_dir():
            cases["denhaag + terrain"] = [CITIES / "denhaag/denhaag.obj", CITIES / "denhaag/denhaag_terrain.obj"]
            cases["rotterdam"] = [CITIES / "rotterdam/rotterdam.obj"]
            cases["ingolstadt"] = [CITIES / "ingolstadt/ingolstadt.obj"]
        print(f"{'scene':26s} {'triangles':>10s} {'seconds':>8s} {'Mtri/s':>7s}")
        for name, paths in cases.items():
            seconds, n = min(timed_load(paths) for _ in range(3))
            print(f"{name:26s} {n:10d} {seconds:8.2f} {n / seconds / 1e6:7.2f}")


if __name__ == "__main__":
    main()
