"""Scene loading speed: the 300k-triangle boxes sample (written to OBJ), the
real city models where present ($SKYPOINT_CITIES or shared/data/cities
beside the checkout) as OBJ and as their source files (CityJSON, CityJSONSeq,
CityGML, gzip-compressed). Measures seconds (best of 3 loads), triangles per
second and the peak of Python's allocations (tracemalloc, numpy included) in
one more load. Writes bench/results/scene-load.json.

Run: python bench/scene_load.py
"""
from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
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


def peak_mib(paths: list[Path]) -> float:
    tracemalloc.start()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        load_scene(paths)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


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
            cases["denhaag source (CityJSON .city.json.gz)"] = [cities / "denhaag/source/DenHaag_01.city.json.gz"]
            cases["rotterdam source (CityJSON .city.json.gz)"] = [
                cities / "rotterdam/source/3-20-DELFSHAVEN.city.json.gz"]
            cases["rotterdam source (CityJSONSeq .city.jsonl.gz)"] = [
                cities / "rotterdam/source/3-20-DELFSHAVEN.city.jsonl.gz"]
            cases["ingolstadt source (CityGML, 10 .xml.gz)"] = sorted((cities / "ingolstadt/source").glob("*.xml.gz"))
            tokyo = sorted((cities / "tokyo/source").glob("*.gml.gz"))
            if tokyo:
                cases["tokyo source (CityGML, geographic)"] = tokyo
        print(f"{'scene':46s} {'triangles':>10s} {'seconds':>8s} {'Mtri/s':>7s} {'peak MiB':>9s}")
        for name, paths in cases.items():
            seconds, n = min(timed_load(paths) for _ in range(3))
            peak = peak_mib(paths)
            mib = sum(p.stat().st_size for p in paths) / 2**20
            print(f"{name:46s} {n:10d} {seconds:8.2f} {n / seconds / 1e6:7.2f} {peak:9.1f}")
            rows.append({"scene": name, "files": [p.name for p in paths], "file_mib": mib, "triangles": n,
                         "seconds": seconds, "mtri_per_s": n / seconds / 1e6, "peak_mib": peak})
    write_result("scene-load", {"scenes": rows}, machine_info=info)


if __name__ == "__main__":
    main()
