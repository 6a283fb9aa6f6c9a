"""`preprocess` = acquire -> nearest approach -> colour, all into the database.

Acquisition commits one transaction per frame (the chunk and its frames row);
a rerun of the same command resumes at the first missing frame after
rebuilding the coverage state from the stored points, so an interrupted run
ends with exactly the points of an uninterrupted one. Colouring then resumes
per batch (colour.py).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.preprocess.colour import ColourReport, Illuminate, colour_database
from skypoint.db.store import PointDatabase, open_database
from skypoint.errors import DatabaseError, InputError
from skypoint.scene import Scene

#: progress(stage, done, total): stage "frames" (frames), "colour" or "visibility" (points).
Progress = Callable[[str, int, int], None]


@dataclass
class PreprocessReport:
    """What one preprocess run did. seconds: per stage ("acquire", "colour")."""

    db: str
    points: int
    new_points: int
    frames: int
    frames_acquired: int
    seconds: dict[str, float] = field(default_factory=dict)
    #: acquisition seconds per stage summed over frames: id_draw, coverage, numpy, store
    acquire_split: dict[str, float] = field(default_factory=dict)
    colour: ColourReport | None = None
    size_bytes: int = 0
    #: the sky visibility stage's report (preprocess --relightable), else None
    visibility: object = None


#: The range --max-splat-px accepts: the point renderer's raster loops grow
#: with its square, and its passes are built and tested up to defaults.POINTS.max_splat_px.
SPLAT_PX_RANGE = (1, defaults.POINTS.max_splat_px)


def check_splat_px(value: int | None) -> None:
    """InputError for a value outside SPLAT_PX_RANGE (None: the default)."""
    lo, hi = SPLAT_PX_RANGE
    if value is not None and not (lo <= int(value) <= hi):
        raise InputError(f"--max-splat-px must be a whole number of pixels from {lo} to {hi}, got {value}")


def acquire_frames(db: PointDatabase, scene: Scene, path: CameraPath, progress: Progress | None = None,
                   ctx=None, stop_after: int | None = None, split: dict[str, float] | None = None) -> int:
    """Acquire the frames not yet in `db`; returns how many were acquired.
    stop_after: acquire at most this many frames (tests of resumption);
    split: filled with seconds per stage (Acquirer.timings plus "store").
    Surfels reach at most the database's max_splat_px and are capped at its
    surfel_max_elongation."""
    from skypoint.preprocess.acquire import Acquirer

    start, n = db.frames_done, path.n_frames
    if progress is not None:
        progress("frames", start, n)
    if start >= n:
        return 0
    from skypoint.gl.context import check_frame_size, shared_context

    ctx = ctx or shared_context()
    check_frame_size(path.resolution, ctx, path.source)
    acq = Acquirer(scene, path, ctx, db.max_splat_px, db.surfel_max_elongation)
    try:
        # The coverage state of frame `start`: every point stored so far, as stored.
        for cid, frame, count, _ in db.chunks(range(start)):
            cols = db.read_chunk_columns(cid, count, ("position", "normal_oct", "footprint"))
            acq.add_points(cols["position"], cols["normal_oct"], cols["footprint"], frame)
        end = n if stop_after is None else min(n, start + stop_after)
        store = 0.0
        for k in range(start, end):
            t0 = time.perf_counter()
            cols = acq.acquire(k)
            t1 = time.perf_counter()
            db.add_frame(k, cols, t1 - t0)
            acq.add_points(cols["position"], cols["normal_oct"], cols["footprint"], k)
            store += time.perf_counter() - t1
            del cols                        # one frame's arrays at a time
            if progress is not None:
                progress("frames", k + 1, n)
        if split is not None:
            split.update(acq.timings, store=store)
    finally:
        acq.release()
    return end - start


def preprocess(scene: Scene, path: CameraPath, db_path: str | Path, *, sky=None, sky_toml: str | None = None,
               lod: bool = True, mu: float | None = None, elements: int | None = None, backend: str = "auto",
               residual: str = "auto", illuminate: Illuminate | None = None, progress: Progress | None = None,
               max_splat_px: int | None = None, relightable: bool = False, farm=None,
               bounces: int = defaults.BOUNCE.bounces) -> PreprocessReport:
    """Build or resume the point database `db_path` for `scene` seen along
    `path`, and colour it under `sky` if given: a sky file's path, or a Sky
    with its file's text `sky_toml` (the database keeps it for playback).
    `path` is local to scene.origin (CameraPath.relative_to); the database
    keeps both local, with the origin and the CRS in its meta. max_splat_px: the largest reach (px) of a point's surfel in
    acquisition and playback (a new database; defaults.ACQUIRE.cover_max_splat_px when None):
    smaller acquires more points and overhangs silhouettes less. bounces: interreflection
    bounces of the colouring (skypoint/light/bounce.py; 0: direct light only).
    relightable: also store every point's sky visibility (visibility.py), so
    `relight` colours it under any other sky without sky rays.
    DatabaseError, before anything is written, for a database of another
    scene or path or of another max_splat_px. farm: a
    skypoint.preprocess.farm.start_farm() that colours on Dask workers
    (None: in this process)."""
    check_splat_px(max_splat_px)
    from skypoint.light.bounce import check_bounces

    bounces = check_bounces(bounces)
    if isinstance(sky, (str, Path)):
        from skypoint.sky.spec import sky_for_scene

        sky, sky_toml = sky_for_scene(sky, scene)
    elif sky is not None and sky_toml is None:
        raise InputError("preprocess: give the sky as its file's path, or sky_toml= with the Sky "
                         "(the database keeps the sky file for playback and export)")
    if not Path(db_path).exists():  # a frame past the GL limits fails before the database is made
        from skypoint.gl.context import check_frame_size, shared_context

        check_frame_size(path.resolution, shared_context(), path.source)
    db = open_database(db_path, "w")
    try:
        before = db.n_points
        new = db.meta("scene_fingerprint") is None
        if not new:
            have = db.max_splat_px
            if max_splat_px is not None and int(max_splat_px) != have:
                raise DatabaseError(f"made with --max-splat-px {have}, not {max_splat_px}; use another --db or "
                                    "delete this one", db_path)
        splat_px = int(defaults.ACQUIRE.cover_max_splat_px if max_splat_px is None else max_splat_px)
        # a new database takes the current default surfel cap; a resumed one keeps its own
        elongation = defaults.ACQUIRE.surfel_max_elongation if new else db.surfel_max_elongation
        place = {"origin": json.dumps([float(x) for x in scene.origin])}
        if scene.crs is not None:
            place["crs"] = scene.crs
        db.initialise(scene.fingerprint(), path.fingerprint(), path.to_json(),
                      {"scene_sources": json.dumps(list(scene.sources)), "triangles": str(scene.n_triangles),
                       "max_splat_px": str(splat_px), "surfel_max_elongation": repr(float(elongation)), **place})
        t0 = time.perf_counter()
        split: dict[str, float] = {}
        acquired = acquire_frames(db, scene, path, progress, split=split)
        seconds = {"acquire": time.perf_counter() - t0}
        report = PreprocessReport(str(db_path), db.n_points, db.n_points - before, path.n_frames, acquired, seconds,
                                  split)
        if sky is not None:
            t0 = time.perf_counter()
            report.colour = colour_database(
                db, scene, sky, sky_toml, lod=lod, mu=mu, elements=elements,
                backend=backend, residual=residual, illuminate=illuminate, farm=farm, bounces=bounces,
                progress=None if progress is None else (lambda d, t: progress("colour", d, t)))
            seconds["colour"] = time.perf_counter() - t0
        if relightable:
            from skypoint.preprocess.visibility import compute_visibility

            t0 = time.perf_counter()
            report.visibility = compute_visibility(
                db, scene, farm=farm, progress=None if progress is None else (lambda d, t: progress("visibility", d, t)))
            seconds["visibility"] = time.perf_counter() - t0
    finally:
        db.close()
    # after close: the WAL is checkpointed into the file
    report.size_bytes = sum(f.stat().st_size for f in (Path(db_path), Path(str(db_path) + "-wal")) if f.exists())
    return report
