"""City scale, streaming: `play --benchmark` and `export` of a database far
larger than its memory budget, against the whole-database renderer
(`--memory all`, every point loaded) in the same run, on the Den Haag street
path (`skypoint path`, 300 frames at 1280x720).

A city-sized database by real preprocess is too slow for a small machine,
so it is synthesised (skypoint.testing.stream_db: points on the triangles
within 150 m of the path, their density falling as 1/d^2 beyond 30 m from
the nearest eye as an acquisition's does, a chunk per frame, the real
writer and codecs).
Each command runs in a process of its own, its peak resident memory taken
from the kernel (its VmHWM, read while it runs). Printed: fps, time to first frame
(from opening the database), peak RSS, resident point bytes at most, chunks
read and evicted.

    python bench/scale.py [--points 20000000] [--quick] [--db DB] [--method auto] [--memory SIZE]
                          [--export-frames 0:100]

Then both renderers in one process, frame about frame (the fps ratio under
the same load). --quick: 2M points. The database is cached under the system temp folder
(by point count). Writes the "stream" part of bench/results/scale.json
(other parts of the file are kept).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import RESULTS, denhaag_workload, machine, write_result


#: The synthetic points' density falls as 1 / d^2 beyond this distance (m) from the
#: nearest eye, as an acquisition's pixel footprints grow.
NEAR_M = 30.0


def make_database(points: int, frames: int, db: Path | None) -> tuple[Path, float | None]:
    """The synthetic Den Haag database of `points` points (cached); seconds to write it (None if cached)."""
    from skypoint.testing.stream_db import write_synthetic_database

    db = db or Path(tempfile.gettempdir()) / f"skypoint-scale-{points}-{frames}-near{NEAR_M:g}.db"
    if db.exists():
        return db, None
    scene, path, sky = denhaag_workload(frames, (1280, 720))
    t = time.perf_counter()
    tmp = db.with_name(db.name + ".part")
    tmp.unlink(missing_ok=True)
    write_synthetic_database(tmp, scene, path, sky, points, near_m=NEAR_M)
    tmp.rename(db)
    return db, time.perf_counter() - t


def _vm_hwm_kb(pid: int) -> int:
    """A live process's peak resident memory so far (kB), 0 once it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def measure(cmd: list[str], label: str, log: Path) -> dict:
    """One command in its own process: exit status, wall seconds, peak RSS
    (MB), its JSON output if any; stdout/stderr to log."""
    t = time.perf_counter()
    hwm = 0
    with open(log, "w") as out, tempfile.TemporaryFile("w+") as so:
        p = subprocess.Popen([sys.executable, "-m", "skypoint", *cmd], stdout=so, stderr=out, text=True)
        # the child's own high-water mark (VmHWM: of its address space after exec;
        # wait4's ru_maxrss would also count this process's memory at the fork)
        while p.poll() is None:
            hwm = max(hwm, _vm_hwm_kb(p.pid))
            time.sleep(0.1)
        status = p.returncode
        so.seek(0)
        stdout = so.read()
    wall = time.perf_counter() - t
    if status != 0:
        raise SystemExit(f"{label}: exit {status}; see {log}")
    row = {"wall_s": wall, "peak_rss_mb": hwm / 1024}
    line = stdout.strip().splitlines()[-1] if stdout.strip() else ""
    if line.startswith("{"):
        row.update(json.loads(line))
    return row


def interleaved_fps(db: Path, method: str, memory: int, count: int, warm: int) -> dict:
    """fps of the streamed and the whole-database renderer in one process,
    frame about frame along the path: both see the same machine load, which
    a shared machine's separate runs do not. The first `warm` frames are
    drawn untimed (the streamer fills its pool), then `count` are timed."""
    from skypoint.camera.view import View
    from skypoint.gl.context import shared_context
    from skypoint.points.sky import sky_map
    from skypoint.render.export import make_source_renderer, open_source, path_exposure

    ctx = shared_context()
    streamed_src, whole_src = open_source(db, None, memory), open_source(db, None, None)
    table, k_exp = sky_map(whole_src.sky), path_exposure(whole_src.sky, None)
    streamed = make_source_renderer(ctx, streamed_src, table, method)
    whole = make_source_renderer(ctx, whole_src, table, method)
    times = {"streamed": 0.0, "whole": 0.0}
    n = whole_src.path.n_frames
    frames = range(min(warm, n - 1), min(warm + count, n))
    same = []
    for k in range(frames.start):  # untimed
        for r in (streamed, whole):
            r.at_frame(k)
            r.render_srgb(View.from_path(whole_src.path, k), k_exp)
    for k in [frames[0], *frames]:  # the first timed frame twice: a warm-up
        view = View.from_path(whole_src.path, k)
        out = {}
        for name, r in (("streamed", streamed), ("whole", whole)):
            t = time.perf_counter()
            r.at_frame(k)
            out[name] = r.render_srgb(view, k_exp).copy()
            times[name] += time.perf_counter() - t
        same.append(float((out["streamed"] == out["whole"]).all(axis=2).mean()))
    streamed.release()
    whole.release()
    return {"frames": len(frames), "from_frame": frames.start, "streamed_fps": (len(frames) + 1) / times["streamed"],
            "whole_fps": (len(frames) + 1) / times["whole"], "ratio": times["whole"] / times["streamed"],
            "same_pixels_min": min(same), "same_pixels_mean": sum(same) / len(same)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=20_000_000)
    ap.add_argument("--quick", action="store_true", help="2M points")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--db", type=Path, default=None)
    ap.add_argument("--method", default="auto")
    ap.add_argument("--memory", default=None, help="the budget (default: play's own)")
    ap.add_argument("--play-frames", default=None, help="the frames play --benchmark draws (A:B; default all)")
    ap.add_argument("--export-frames", default="0:60", help="the frames export writes (A:B)")
    ap.add_argument("--no-export-whole", action="store_true", help="skip export --memory all (its memory is play's)")
    ap.add_argument("--interleaved", type=int, default=60, help="frames of the interleaved fps (0: skip)")
    ap.add_argument("--warm", type=int, default=30, help="frames drawn untimed before the interleaved ones")
    args = ap.parse_args()
    points = 2_000_000 if args.quick else args.points
    info = machine()
    db, build_s = make_database(points, args.frames, args.db)
    logs = Path(tempfile.mkdtemp(prefix="skypoint-scale-"))
    budget = [] if args.memory is None else ["--memory", args.memory]
    t = time.perf_counter()
    opened = subprocess.run([sys.executable, "-m", "skypoint", "info", str(db), "--json"], capture_output=True,
                            text=True, check=True)
    info_s = time.perf_counter() - t
    n = json.loads(opened.stdout)["points"]
    print(f"{db}: {n:,} points, {args.frames} frames at 1280x720"
          + (f" (written in {build_s:.0f} s)" if build_s else " (cached)") + f"; `skypoint info` {info_s:.2f} s")
    rows = {}
    some = [] if args.play_frames is None else ["--frames", args.play_frames]
    runs = [("play_stream", ["play", str(db), "--benchmark", "--method", args.method, *some, *budget]),
            ("play_whole", ["play", str(db), "--benchmark", "--method", args.method, *some, "--memory", "all"]),
            ("export_stream", ["export", str(db), "--out", str(logs / "stream.mp4"), "--frames", args.export_frames,
                               "--method", args.method, "--quiet", *budget]),
            ("export_whole", ["export", str(db), "--out", str(logs / "whole.mp4"), "--frames", args.export_frames,
                              "--method", args.method, "--quiet", "--memory", "all"])]
    for label, cmd in runs[:3] if args.no_export_whole else runs:
        rows[label] = measure(cmd, label, logs / f"{label}.log")
        r = rows[label]
        extra = f", {r['fps']:.2f} fps, first frame {r['first_frame_s']:.1f} s" if "fps" in r else ""
        print(f"  {label:14s} peak RSS {r['peak_rss_mb']:7.0f} MB, {r['wall_s']:6.1f} s{extra}")
    ps, pw = rows["play_stream"], rows["play_whole"]
    st = ps["stream"]
    print(f"  fps streamed / whole: {ps['fps'] / pw['fps']:.3f}; resident points at most "
          f"{st['peak_resident_bytes'] / 1e6:.0f} MB of a {st['memory_bytes'] / 1e6:.0f} MB budget; "
          f"{st['read']} chunk reads of {st['chunks']}, {st['evicted']} evicted, {st['waits']} frames waited "
          f"({st['wait_seconds']:.1f} s)")
    result = {"db": "synthetic Den Haag" if args.db is None else str(args.db), "points": n, "frames": args.frames,
              "resolution": [1280, 720], "method": ps["method"], "budget_bytes": st["memory_bytes"],
              "export_frames": args.export_frames, "play_frames": args.play_frames, "info_s": info_s, "build_s": build_s,
              "fps_ratio": ps["fps"] / pw["fps"], **rows}
    old = RESULTS / "scale.json"
    results = json.loads(old.read_text())["results"] if old.exists() else {}
    results["stream"] = result
    write_result("scale", results, machine_info=info)  # now, and again with the interleaved run
    from skypoint.points.stream import parse_memory

    inter = interleaved_fps(db, args.method, parse_memory(args.memory), args.interleaved, args.warm) if args.interleaved else {}
    if inter:
        print(f"  interleaved in one process (frames {inter['from_frame']}+{inter['frames']}): streamed {inter['streamed_fps']:.2f} fps, whole "
                  f"{inter['whole_fps']:.2f} fps ({inter['ratio']:.3f}x); same pixels >= {inter['same_pixels_min']:.4f}")
    if inter:
        result["interleaved"] = inter
        write_result("scale", results, machine_info=info)


if __name__ == "__main__":
    main()
