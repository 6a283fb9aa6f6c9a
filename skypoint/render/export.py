"""`export`: render the stored flythrough to an MP4, a PNG sequence or linear
EXR frames, with one exposure for the whole path (tonemap.exposure_for_sky)
so exported frames and `skypoint render` of the same frame compare.

Works on arrays (PlaybackSource) so it is testable without a database;
`open_source` builds one from a database file.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skypoint.camera.path import CameraPath
from skypoint.constants import REC709_LUMA
from skypoint.errors import DatabaseError, InputError
from skypoint.points.cloud import PointCloud


@dataclass(frozen=True)
class PlaybackSource:
    """What play and export draw: the points, the path and the sky (or None).
    cloud None: streamed from database `name` (memory: the budget in bytes,
    colouring: which colouring; make_source_renderer)."""

    cloud: PointCloud | None
    path: CameraPath
    sky: object | None
    name: str = "<memory>"
    frames_done: int | None = None
    memory: int | None = None
    colouring: str | None = None
    points: int | None = None

    @property
    def n_points(self) -> int:
        return self.cloud.n_points if self.cloud is not None else int(self.points or 0)


@dataclass(frozen=True)
class ExportResult:
    """out: the file or folder written; frames: how many; seconds: wall time."""

    out: Path
    frames: int
    seconds: float


def open_source(db_path: str | Path, colouring: str | None = None, memory: int | None = None) -> PlaybackSource:
    """Read a database's committed points, path and sky, or with `memory`
    (bytes) only its path, sky and chunk count, for streaming within that
    budget (make_source_renderer). DatabaseError when it has no points or
    no colours (the reader names the file)."""
    from skypoint.db import open_database
    from skypoint.points.cloud import cloud_from_database

    with open_database(db_path, mode="r") as db:
        info = db.info()
        running = db.being_written
        if db.n_points == 0:
            if running:
                raise DatabaseError("the database has no points yet: a preprocess is writing it; try again when "
                                    "it has committed frames", db_path)
            raise DatabaseError("the database has no points yet (run skypoint preprocess)", db_path)
        path = db.camera_path()
        try:
            sky = db.sky(colouring)
            cloud = cloud_from_database(db, colouring) if memory is None else None
            if memory is not None:
                db.colouring_id(colouring)  # a colouring to stream (DatabaseError as reading it)
        except DatabaseError as exc:
            if running and colouring is None and not any(c["completed"] for c in info["colourings"]):
                raise DatabaseError("the database has no colours yet: a preprocess is writing it; try again when "
                                    "its colouring is complete", db_path) from None
            raise exc
        done = int(info.get("frames_done", path.n_frames))
    if done < path.n_frames:
        warnings.warn(f"{db_path}: still being written ({done} of {path.n_frames} frames committed); "
                      "showing the committed points")
    return PlaybackSource(cloud, path, sky, str(db_path), done, memory, colouring, int(info["points"]))


def make_source_renderer(ctx, source: PlaybackSource, sky_table: np.ndarray, method: str = "auto", colours=None):
    """The point renderer of `method` for a source: a whole-cloud renderer
    (make_point_renderer), or for a streamed source a StreamedRenderer within
    its memory budget, colours (points.colours.ChunkColours) by default the
    stored colouring's."""
    from skypoint.gl.point_renderers import make_point_renderer

    if source.cloud is not None:
        return make_point_renderer(ctx, source.cloud, source.path.resolution, sky_table, method)
    from skypoint import defaults
    from skypoint.db import open_database
    from skypoint.gl.point_renderers.streamed import make_streamed_renderer
    from skypoint.points.colours import StoredColours

    with open_database(source.name, mode="r") as db:
        reach = min(db.max_splat_px, defaults.POINTS.max_splat_px)
    return make_streamed_renderer(ctx, source.name, source.path, source.path.resolution, sky_table, method,
                                  source.memory, colours or StoredColours(source.colouring), source.colouring,
                                  reach, source.n_points)


def parse_frames(spec: str | None, n_frames: int, where: str = "--frames") -> range:
    """'A:B' (Python slice: A included, B excluded, either may be empty) or a
    single frame 'K' -> range of frame numbers within [0, n_frames)."""
    if spec is None:
        return range(n_frames)
    try:
        if ":" in spec:
            a, b = spec.split(":", 1)
            start = int(a) if a.strip() else 0
            stop = int(b) if b.strip() else n_frames
        else:
            start = int(spec)
            stop = start + 1
    except ValueError:
        raise InputError(f"--frames must be A:B or K (whole numbers), got '{spec}'", where) from None
    if not (0 <= start < stop <= n_frames):
        raise InputError(f"--frames {spec} is outside the path's frames 0:{n_frames}", where)
    return range(start, stop)


def path_exposure(sky, cloud: PointCloud | None, stops: float = 0.0) -> float:
    """The one exposure of the whole path: tonemap.exposure_for_sky, or with no
    sky the rule's fallback on the points' 95th-percentile luminance."""
    from skypoint.points.tonemap import WHITE_POINT, exposure_for_sky

    if sky is not None:
        return exposure_for_sky(sky, stops)
    lum = cloud.rgb @ REC709_LUMA.astype(np.float32) if cloud is not None and cloud.n_points else np.ones(1)
    return float(WHITE_POINT / max(float(np.percentile(lum, 95)), 1e-6) * 2.0**stops)


def export_frames(source: PlaybackSource, out: str | Path, fmt: str = "mp4", frames: range | None = None,
                  stops: float = 0.0, method: str = "auto", progress: bool = True, ctx=None,
                  exposure: float | None = None, overlay=None) -> ExportResult:
    """Render `frames` (default all) of the source's path and write them.

    mp4: one H.264 file at the path's fps; png: out/frame_K.png sRGB; exr:
    out/frame_K.exr linear cd/m^2 + lux. Nothing half-written remains.
    exposure: a fixed k instead of the path's (false colour: 1); overlay:
    image (h, w, 3) uint8 -> image, drawn on each mp4/png frame (a legend)."""
    from tqdm import tqdm

    from skypoint.gl.context import shared_context
    from skypoint.render.frames_io import FrameSink, check_format
    from skypoint.points.cpu import COMPILE_NOTICE
    from skypoint.points.sky import sky_map
    from skypoint.camera.view import View

    t0 = time.perf_counter()
    out = Path(out)
    fmt = check_format(fmt, out)
    path = source.path
    frames = range(path.n_frames) if frames is None else frames
    k_exp = path_exposure(source.sky, source.cloud, stops) if exposure is None else exposure
    ctx = ctx or shared_context()
    renderer = make_source_renderer(ctx, source, sky_map(source.sky), method)
    sink = FrameSink(out, fmt, path.fps, path.resolution)   # before the bar: an unwritable output says so alone
    bar = tqdm(frames, desc=f"export {out.name}", unit="frame", disable=not progress, leave=False)
    if renderer.compiles_first_frame:
        bar.set_postfix_str(COMPILE_NOTICE)
    try:
        with sink:
            for i, k in enumerate(bar):
                if i == 1 and renderer.compiles_first_frame:
                    bar.set_postfix_str("")  # the first frame compiled the loops
                view = View.from_path(path, k)
                renderer.at_frame(k)
                if fmt == "exr":
                    frame = renderer.render(view, k_exp)
                    sink.linear(k, frame.linear, frame.lux)
                    continue
                # the renderer's sRGB target is tonemap.to_8bit done on the GPU (clamp
                # of k*L, IEC sRGB, round to nearest): one 3-byte readback per frame
                image = renderer.render_srgb(view, k_exp)
                sink.srgb(k, image if overlay is None else overlay(image))
    finally:
        renderer.release()
    return ExportResult(out, len(frames), time.perf_counter() - t0)
