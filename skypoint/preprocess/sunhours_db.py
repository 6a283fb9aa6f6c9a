"""`skypoint sunhours`: each stored point's hours of direct sun on one day,
written in `skypoint points` order (docs/sunhours.md).

The shadows need the scene's triangles, which the database does not store:
it keeps the scene files' names (meta scene_sources) and the scene's
fingerprint, so the scene is the files given, else those names (as given to
preprocess, tried from the working folder and then from the database's
folder), and must match the fingerprint. The place is the database's CRS and
origin (skypoint.sky.place) unless a latitude and longitude are given.
"""
from __future__ import annotations

import dataclasses
import datetime as dt
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from skypoint import defaults
from skypoint.db.store import PointDatabase
from skypoint.errors import DatabaseError, InputError
from skypoint.light.sunhours import SunHoursStats, SunPath, sunlight_hours
from skypoint.sky.place import PlaceMismatch, ScenePlace, SunPlace, resolve_sun_place


@dataclass(frozen=True)
class SunHoursReport:
    """What one run did: points, rays, seconds, the hours' mean and range."""

    points: int
    stats: SunHoursStats
    seconds: float
    mean_hours: float
    max_hours: float


def database_scene(db: PointDatabase, scene_files: Sequence[str | Path] = (), lod: str | None = None,
                   materials=None):
    """The Scene the database was made from, local to the database's origin:
    `scene_files`, else the files its preprocess read. InputError when none
    can be found or they are another scene (another fingerprint)."""
    from skypoint.scene import load_scene

    files = [Path(f) for f in scene_files]
    if not files:
        names = json.loads(db.meta("scene_sources", "[]") or "[]")
        if not names:
            raise InputError("the database does not name its scene files; give them after DB", db.path)
        files = [_find(Path(name), Path(db.path).parent) for name in names]
    scene = load_scene(files, lod=lod, materials=materials, origin=db.origin)
    have = db.meta("scene_fingerprint")
    if have is not None and scene.fingerprint() != have:
        raise InputError(f"{' '.join(map(str, files))} is not the scene this database was made from (fingerprint "
                         f"{scene.fingerprint()}, the database's {have}); give its scene files, with the --lod "
                         "and --materials preprocess had", db.path)
    return scene


def _find(name: Path, db_folder: Path) -> Path:
    if name.is_file() or name.is_absolute():
        return name
    beside = db_folder / name
    if beside.is_file():
        return beside
    raise InputError(f"the database's scene file {name} is not found from here or beside the database; give the "
                     "scene files after DB", name)


def database_place(db: PointDatabase, latitude: float | None, longitude: float | None) -> SunPlace:
    """Where the sun is computed: --latitude/--longitude, else the database's
    origin in its CRS; the grid convergence from the CRS either way."""
    if (latitude is None) != (longitude is None):
        raise InputError("give both --latitude and --longitude, or neither to take the place from the "
                         "database's CRS", "--latitude" if latitude is None else "--longitude")
    try:
        place = resolve_sun_place(latitude, longitude, ScenePlace(db.origin, db.crs))
    except PlaceMismatch as exc:
        raise InputError(str(exc).replace("[sun] latitude/longitude", "--latitude/--longitude"), "--latitude") \
            from None
    if place is None:
        raise InputError("the database's scene has no CRS, so its place is unknown; give --latitude and "
                         "--longitude (and --tz)", db.path)
    return place if latitude is None else dataclasses.replace(place, source="--latitude/--longitude")


def check_points(db: PointDatabase) -> None:
    """DatabaseError when the database holds no points (saying why)."""
    if db.n_points == 0:
        why = "a preprocess is writing it; try again when it has committed frames" if db.being_written else \
            "run skypoint preprocess"
        raise DatabaseError(f"the database has no points ({why})", db.path)


def points_hours(db: PointDatabase, scene, path: SunPath, coarse: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> tuple[np.ndarray, SunHoursStats]:
    """(N,) float32 hours of every committed point in `skypoint points` order, and the rays it cost."""
    from skypoint.light.rays import ray_caster

    rows = db.chunks()
    frames = range(max((r[1] for r in rows), default=-1) + 1)
    n = sum(r[2] for r in rows)
    check_points(db)
    rays = ray_caster(scene, quality="high")
    hours = np.empty(n, np.float32)
    batch = defaults.SUNHOURS.chunk_points
    pos, nrm, start, filled = [], [], 0, 0
    rays_cast = 0

    def flush():
        nonlocal start, rays_cast
        p, q = np.concatenate(pos), np.concatenate(nrm)
        h, st = sunlight_hours(rays, p, q, path, coarse=coarse, chunk_points=batch)
        hours[start:start + len(h)] = h
        start += len(h)
        rays_cast += st.rays
        pos.clear()
        nrm.clear()
        if progress is not None:
            progress(start, n)

    for part in db.iter_chunks(("position", "normal"), frames=frames):
        pos.append(part["position"])
        nrm.append(part["normal"])
        filled += len(part["position"])
        if filled >= batch:
            flush()
            filled = 0
    if pos:
        flush()
    if start != n:
        raise DatabaseError(f"read {start} of {n} points (the database changed while it was read)", db.path)
    return hours, SunHoursStats(rays_cast, n, int(np.count_nonzero(path.up)))


def write_sunhours(db: PointDatabase, scene, path: SunPath, out: str | Path,
                   coarse: int | None = None,
                   progress: Callable[[int, int], None] | None = None) -> SunHoursReport:
    """Hours of every point to `out`: .npz with `hours` (float32 h) and
    `position` (float64 world m), or .ply / .las / .laz with everything
    `skypoint points` writes and `hours` beside it. Nothing half-written."""
    from skypoint.preprocess.export_points import FORMATS, export_points

    out = Path(out)
    if out.suffix.lower() not in FORMATS:       # before the rays
        raise InputError(f"unknown points format '{out.suffix}'; use one of {', '.join(FORMATS)}", out)
    t0 = time.perf_counter()
    hours, stats = points_hours(db, scene, path, coarse, progress)
    seconds = time.perf_counter() - t0
    export_points(db, out, extra={"hours": hours}, npz_fields=("position",))
    return SunHoursReport(len(hours), stats, seconds, float(hours.mean()), float(hours.max()))


def describe_window(path: SunPath, zone: dt.tzinfo) -> str:
    """One line: the window in local time, the step and the sun's hours above min_altitude."""
    if not path.times:
        return "an empty window"
    half = dt.timedelta(hours=path.step_hours / 2)
    a, b = (path.times[0] - half).astimezone(zone), (path.times[-1] + half).astimezone(zone)
    until = "24:00" if b.date() > a.date() and b.time() == dt.time(0) else f"{b:%H:%M}"
    return (f"{a:%Y-%m-%d %H:%M} to {until} ({a:%z}), {len(path.times)} steps of {path.step_hours * 60:g} min; "
            f"sun above {path.min_altitude:g} deg for {path.day_hours:.2f} h")
