"""What every bench script shares: the machine, peak memory, best-of timing,
the results files (bench/results/<name>.json) and the workloads more than one
script measures.

Bench scripts run from the repository root as `python bench/NAME.py`, so
their own folder is first on sys.path and `from _common import ...` finds
this module (not under `python -P` / PYTHONSAFEPATH).
"""
from __future__ import annotations

import json
import math
import os
import platform
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RESULTS = HERE / "results"

#: The paper's figures (Takada, Dobashi & Yamamoto, section 5), printed and tabled beside skypoint's.
PAPER = {"still_full_s": 107.2, "still_lod_s": 69.8, "still_speedup": 1.5, "still_mean_diff_8bit": 7.2,
         "rerender_s_per_frame": 120.0, "rerender_total_s": 3600.0, "points": 720_000,
         "colour_s": 45 * 60.0, "playback_fps": 9.5, "elements": 471}


# --- the machine, memory, timing --------------------------------------------------------------------------------

def machine(gl: bool = True) -> dict:
    """What the figures were measured on: cpu model, cores, memory (GB),
    the GL renderer (gl=True; 'unavailable' without a context), python and
    numpy versions, the 1-minute load average at the call."""
    cpu = platform.processor() or "unknown"
    memory_gb = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                memory_gb = round(int(line.split()[1]) / 2**20, 1)
                break
    except OSError:
        pass
    out = {"cpu": cpu, "cores": os.cpu_count(), "memory_gb": memory_gb}
    if gl:
        try:
            from skypoint.gl.context import renderer_name, shared_context

            out["gl"] = renderer_name(shared_context())
        except Exception:  # no GL context here: the figures say so rather than fail
            out["gl"] = "unavailable"
    out.update({"python": platform.python_version(), "numpy": np.__version__, "load_average": os.getloadavg()[0]})
    return out


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far (MiB; Linux ru_maxrss is KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def best_time(fn, repeat: int = 1) -> tuple[float, object]:
    """(seconds, result): the fastest of `repeat` calls of fn() (at least one)."""
    best, out = math.inf, None
    for _ in range(max(1, int(repeat))):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


# --- results files ----------------------------------------------------------------------------------------------

def _commit() -> str | None:
    """The checkout's short commit, '+dirty' when tracked files outside bench/results
    have changes; None outside git."""
    try:
        sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":!bench/results"], capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return (sha + ("+dirty" if dirty else "")) or None


def _plain(value):
    """JSON-ready copy: numpy scalars and arrays as Python numbers and lists, paths as str."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def command_line(argv: list[str] | None = None) -> str:
    """The command that runs this script with `argv` (default: sys.argv[1:]),
    the script's path relative to the repository root."""
    script = Path(sys.argv[0]).resolve()
    try:
        script = script.relative_to(REPO)
    except ValueError:
        pass
    return shlex.join(["python", str(script), *(sys.argv[1:] if argv is None else [str(a) for a in argv])])


def write_result(name: str, results: dict, argv: list[str] | None = None, out_dir: Path | None = None, *,
                 machine_info: dict | None = None) -> Path:
    """Write bench/results/<name>.json (or out_dir/<name>.json):
    {"name", "command", "date" (UTC, ISO 8601), "commit", "machine", "results"}.
    argv: the script's arguments (default sys.argv[1:]); machine_info: machine()
    taken earlier (default: now). Returns the file's path."""
    out_dir = RESULTS if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"name": name, "command": command_line(argv),
           "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "commit": _commit(),
           "machine": machine_info if machine_info is not None else machine(), "results": _plain(results)}
    path = out_dir / f"{name}.json"
    path.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {path}")
    return path


# --- shared workloads -------------------------------------------------------------------------------------------

def cities_dir() -> Path:
    """The real city models: $SKYPOINT_CITIES, else shared/data/cities beside the checkout."""
    if "SKYPOINT_CITIES" in os.environ:
        return Path(os.environ["SKYPOINT_CITIES"])
    return REPO.parent / "shared" / "data" / "cities"


def denhaag_files() -> tuple[Path, Path]:
    """Den Haag's buildings and terrain OBJ files."""
    d = cities_dir() / "denhaag"
    return d / "denhaag.obj", d / "denhaag_terrain.obj"


def denhaag_workload(frames: int = 300, resolution=(1280, 720)):
    """(scene, path, sky_toml): Den Haag buildings + terrain, the street path,
    the boxes sample's clear sky (471 elements)."""
    from skypoint.camera.street import street_path
    from skypoint.samples.boxes import SKY_TOML
    from skypoint.scene import load_scene

    files = denhaag_files()
    buildings, terrain = load_scene([files[0]]), load_scene([files[1]])
    scene = load_scene(list(files))
    return scene, street_path(buildings, terrain, frames, resolution).path, SKY_TOML


#: Bumped when acquire_points' rule changes, so the cached playback workload is
#: rebuilt (2: a crack the resolve filled is a hole, not covered).
WORKLOAD_RULE = 2


def playback_workload(n_points: int = 0):
    """The boxes sample's path, its points acquired from the mesh the paper's
    way, stopping at n_points (0: every frame's); cached under the system temp
    folder. A PlaybackSource."""
    from skypoint import defaults
    from skypoint.gl.context import shared_context
    from skypoint.render.export import PlaybackSource
    from skypoint.points.cloud import make_cloud
    from skypoint.testing.points_synthetic import acquire_points
    from skypoint.samples.boxes import boxes_sample
    from skypoint.sky.model import make_sky, make_sun

    sample = boxes_sample()
    sky = make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(40.0, 150.0, 75000.0))
    path = sample.path
    # the points acquired depend on the surfels' shape (coverage by drawing)
    cache = Path(tempfile.gettempdir()) / (f"skypoint_bench_playback_{n_points}_{path.fingerprint()[:8]}"
                                           f"_e{defaults.ACQUIRE.surfel_max_elongation:g}_v{WORKLOAD_RULE}.npz")
    if cache.exists():
        pts = dict(np.load(cache))
    else:
        pts = acquire_points(shared_context(), sample.scene, path, sky, limit=n_points or None)
        np.savez(cache, **pts)
    cloud = make_cloud(pts["position"], pts["rgb"], pts["footprint"], pts["lux"], pts["normal"],
                       path.eyes[pts["frame"]])
    return PlaybackSource(cloud, path, sky, "boxes_sample")


def surface_estimates(cloud) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{rule: (area (c,), axis_area (c, 3))}: the point renderer's LOD surface
    rule (PointCloud.chunk_area) and the two estimates it combines
    (PointCloud.chunk_area_sums)."""
    return {"shipped": cloud.chunk_area(), **cloud.chunk_area_sums()}


#: The pooled still LOD's window (pixels a side).
POOL = 5


def _diff(a: np.ndarray, img, k: float) -> np.ndarray:
    from skypoint.points.tonemap import to_8bit

    return np.abs(a.astype(int) - to_8bit(img.linear, k).astype(int))


def still_compare(scene, sky, path, elements, frame: int, backend: str = "auto", mu: float | None = None,
                  granularity: str = "polygon", pixel_mu: float | None = None, pool: int = POOL,
                  engine_full: bool = False, repeat: int = 1) -> dict:
    """The full image against the LOD image of one frame, same exposure; "_images"
    holds both as sRGB uint8 (full, lod). Also the per-pixel LOD image at
    pixel_mu (default: the engine's, as for database points): still_pixel_*
    keys; and the same with the residual pooled over pool x pool pixels
    (raycast only): still_pool_* keys. Each image is rendered `repeat` times,
    the images in turn, and timed by its fastest render (the renders are
    deterministic), so a load that comes and goes weighs on every image alike."""
    from skypoint.backends import choose_backend, default_residual
    from skypoint.light.lod import default_mu
    from skypoint.render.still import render_frame
    from skypoint.points.tonemap import exposure_for_sky, to_8bit

    k = exposure_for_sky(sky)
    raycast = choose_backend(backend) == "raycast"
    if pixel_mu is None:
        pixel_mu = default_mu(elements, sky.sun, "sampled" if raycast else default_residual(backend))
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
