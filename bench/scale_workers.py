"""The colouring on Dask workers against one process, on one database, and
acquisition against colouring on a long path.

Acquires the workload's points once in this process (no sky: the acquisition
seconds), then colours copies of that database: in this process (the plain
path, `preprocess` without --workers), on a LocalCluster of 1 worker (the
farm's overhead alone) and of each count in --workers. Per run: wall seconds,
per-task seconds (mean, p95) of compute on the worker, read, submit, gather
and write in the writer, the job's setup (sent to the workers once) and each
worker's engine build, the cluster's start; and whether the colours equal the
plain run's bitwise. Prints how the colouring scales: measured up to the
cores here, beyond them on paper from the per-task costs (the writer's serial
share per task bounds the speed-up).

    python bench/scale_workers.py [--city] [--frames N] [--resolution W H] [--workers 2] [--elements N]

Default workload: the townscape sample's whole path; --city: Den Haag (the
street path of _common.denhaag_workload) at --frames/--resolution.
Writes bench/results/scale_workers.json.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import machine, write_result

COLOURS = ("sky_lux", "sun_lux", "rgb", "elements_used")
PARTS = ("compute", "read", "submit", "gather", "write", "open")


def workload(args):
    """(name, scene, path, sky_toml)."""
    if args.city:
        from _common import denhaag_workload

        scene, path, sky_toml = denhaag_workload(args.frames, tuple(args.resolution))
        return f"Den Haag street path, {args.frames} frames at {args.resolution[0]}x{args.resolution[1]}", \
            scene, path, sky_toml
    from skypoint.samples.townscape import townscape_sample

    s = townscape_sample()
    return f"townscape sample, {s.path.n_frames} frames", s.scene, s.path, s.sky_toml


def summary(values: list[float]) -> dict:
    a = np.asarray(values, float)
    if len(a) == 0:
        return {"mean": 0.0, "p95": 0.0, "sum": 0.0}
    return {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "sum": float(a.sum())}


def colour_run(grey: Path, db: Path, scene, sky, sky_toml: str, elements: int | None, workers: int | None) -> dict:
    """Colour a copy of `grey` at `db`: in this process (workers None) or on
    a LocalCluster of `workers` processes (started and timed here)."""
    from skypoint.db.store import open_database
    from skypoint.preprocess.colour import colour_database
    from skypoint.preprocess.farm import FarmStats

    shutil.copy(grey, db)
    farm, start_s = None, 0.0
    if workers is not None:
        from skypoint.preprocess.dask_farm import DaskFarm

        t0 = time.perf_counter()
        farm = DaskFarm.start(workers=workers)
        farm.client.wait_for_workers(workers)
        start_s = time.perf_counter() - t0
    stats = FarmStats()
    try:
        with open_database(db, "w") as d:
            t0 = time.perf_counter()
            rep = colour_database(d, scene, sky, sky_toml, elements=elements, farm=farm, stats=stats)
            wall = time.perf_counter() - t0
    finally:
        if farm is not None:
            farm.close()
    out = {"workers": workers, "wall_s": wall, "cluster_start_s": start_s, "tasks": len(stats.compute),
           "points": rep.points, "elements": rep.elements, "setup_s": stats.setup,
           "worker_engines": sum(1 for x in stats.open if x > 0)}
    for k in PARTS:
        out[k] = summary([x for x in getattr(stats, k) if k != "open" or x > 0])
    return out


def colours(db: Path) -> dict[str, np.ndarray]:
    from skypoint.db.store import open_database

    with open_database(db) as d:
        return d.read(COLOURS)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", action="store_true", help="Den Haag's street path instead of the townscape")
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--resolution", type=int, nargs=2, default=(1280, 720))
    ap.add_argument("--workers", type=int, nargs="+", default=[os.cpu_count() or 2],
                    help="LocalCluster sizes besides 1 (default: the cores here)")
    ap.add_argument("--elements", type=int, default=None, help="sky elements (default: the sky file's)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="folder that keeps the acquired database (and its seconds) for the next run")
    args = ap.parse_args()
    info = machine()
    from skypoint.preprocess import preprocess
    from skypoint.sky.spec import sky_for_scene

    name, scene, path, sky_toml = workload(args)
    print(f"workload: {name}; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "sky.toml").write_text(sky_toml)
        sky, _ = sky_for_scene(tmp / "sky.toml", scene)
        grey = tmp / "grey.db"
        kept = None if args.keep is None else args.keep / f"grey-{path.fingerprint()[:12]}.db"
        if kept is not None and kept.exists():
            shutil.copy(kept, grey)
            acquired = json.loads(kept.with_suffix(".json").read_text())
            acquire_s, points, frames = acquired["acquire_s"], acquired["points"], acquired["frames"]
        else:
            t0 = time.perf_counter()
            rep = preprocess(scene, path, grey)
            acquire_s, points, frames = time.perf_counter() - t0, rep.points, rep.frames
            if kept is not None:
                kept.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(grey, kept)
                kept.with_suffix(".json").write_text(json.dumps({"acquire_s": acquire_s, "points": points,
                                                                 "frames": frames}))
        print(f"acquisition: {points} points in {acquire_s:.1f} s ({frames} frames, this process)")
        runs = [colour_run(grey, tmp / "here.db", scene, sky, sky_toml, args.elements, None)]
        ref = colours(tmp / "here.db")
        for n in [1, *[w for w in args.workers if w != 1]]:
            r = colour_run(grey, tmp / f"w{n}.db", scene, sky, sky_toml, args.elements, n)
            got = colours(tmp / f"w{n}.db")
            r["bitwise_equal"] = all(np.array_equal(ref[k], got[k]) for k in COLOURS)
            runs.append(r)
    here = runs[0]
    colour_s = here["wall_s"]
    share = acquire_s / (acquire_s + colour_s)
    print(f"colouring in this process: {colour_s:.1f} s ({here['elements']} elements, "
          f"{here['points'] / colour_s:.0f} points/s); acquisition is {100 * share:.0f} % of the preprocess")
    print(f"{'run':>10} {'wall s':>8} {'speed-up':>8} {'tasks':>5} {'compute':>13} {'read':>11} {'submit':>11} "
          f"{'gather':>11} {'write':>11}  (per task: mean/p95 s)")
    for r in runs:
        label = "1 process" if r["workers"] is None else f"{r['workers']} workers"
        cells = " ".join(f"{r[k]['mean']:6.3f}/{r[k]['p95']:<6.3f}" for k in ("compute", "read", "submit",
                                                                                "gather", "write"))
        eq = "" if r["workers"] is None else f"  bitwise equal: {r['bitwise_equal']}"
        print(f"{label:>10} {r['wall_s']:8.2f} {colour_s / r['wall_s']:8.2f} {r['tasks']:5d} {cells}{eq}")
        if r["workers"] is not None:
            print(f"{'':>10} cluster start {r['cluster_start_s']:.1f} s, job to workers {r['setup_s']:.2f} s, "
                  f"engine build per worker {r['open']['mean']:.2f} s")
    # on paper: the writer does read + submit + gather + write per task, in series; workers compute in parallel
    one = next(r for r in runs if r["workers"] == 1)
    serial = sum(one[k]["mean"] for k in ("read", "submit", "gather", "write"))
    compute = here["compute"]["mean"]
    bound = compute / serial if serial > 0 else float("inf")
    print(f"on paper: a task computes {compute:.3f} s (one process, all cores) and costs the writer {serial:.3f} s, "
          f"so the writer keeps up with about {bound:.0f} workers of this machine's speed")
    write_result("scale_workers", {"workload": name, "points": points, "frames": frames,
                                   "acquire_s": acquire_s, "colour_s": colour_s, "acquire_share": share,
                                   "writer_serial_s_per_task": serial, "writer_bound_workers": bound,
                                   "runs": runs}, machine_info=info)


if __name__ == "__main__":
    sys.exit(main())
