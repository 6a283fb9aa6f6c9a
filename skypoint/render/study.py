"""`export --times A/B --step S`: the shadow study, a time-lapse of the stored
points relit at each instant from their stored sky visibility
(docs/relight.md#shadow-study).

Each instant's sky is the template sky (the database's colouring, or a sky
file) with its [sun] given that time: type, brightness and the sun's DNI come
from the file, the place from the file's latitude/longitude or the database's
CRS, exactly as `skypoint relight` reads a sky file. The points are relit by
the relight kernel; the sun's shadow is one ray per point through the ray
engine, cast only for the points of the chunks the frame can draw. One
exposure serves the whole study (the brightest instant's), so the evening
darkens. With --frame K every instant is drawn from frame K; without it the
path's frames and the instants are zipped and the shorter one sets the length.
"""
from __future__ import annotations

import copy
import dataclasses
import datetime as dt
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.errors import DatabaseError, InputError
from skypoint.render.export import ExportResult


@dataclass(frozen=True)
class StudyPlan:
    """Which path frame draws which instant: pairs (frame, instant index), the
    two counts the pairing started from, and whether they were zipped (else
    every instant is drawn from one frame)."""

    pairs: tuple[tuple[int, int], ...]
    n_frames: int
    n_instants: int
    zipped: bool = True

    def note(self) -> str | None:
        """One line when zipping left frames or instants out, else None."""
        if not self.zipped or self.n_frames == self.n_instants or len(self.pairs) == 0:
            return None
        extra = "instants" if self.n_instants > self.n_frames else "path frames"
        return (f"{self.n_frames} path frames and {self.n_instants} instants: the study draws the first "
                f"{len(self.pairs)} of each and leaves the other {extra} out")


def study_instants(times: str, step: str) -> list[dt.datetime]:
    """The instants of `--times A/B --step S`, each in the zone the start was
    given in (for the clock); InputError for a time without zone, a zero step
    or a range that ends before it starts."""
    from skypoint.sky.clock import instants, parse_range, parse_step

    start, end = parse_range(times, "--times")
    zone = start.tzinfo
    return [t.astimezone(zone) for t in instants(start, end, parse_step(step, "--step"))]


def plan_study(n_path_frames: int, n_instants: int, frame: int | None, frames: range | None = None) -> StudyPlan:
    """Every instant at `frame`, or (frames, default the whole path) zipped with the instants."""
    if frame is not None:
        if not 0 <= frame < n_path_frames:
            raise InputError(f"--frame {frame} is outside the path's frames 0 to {n_path_frames - 1}", "--frame")
        return StudyPlan(tuple((frame, i) for i in range(n_instants)), 1, n_instants, zipped=False)
    frames = range(n_path_frames) if frames is None else frames
    return StudyPlan(tuple(zip(frames, range(n_instants))), len(frames), n_instants)


def _sky_template(db, sky_file: str | None, colouring: str | None) -> tuple[dict, str | None]:
    """(parsed TOML, its file or None) of the sky the study moves the sun of."""
    if sky_file is not None:
        p = Path(sky_file)
        if not p.is_file():
            raise InputError("sky file not found", p)
        from skypoint.sky.spec import load_sky

        load_sky(p, _scene_place(db))  # the file's own errors, with their lines
        return tomllib.loads(p.read_text(encoding="utf-8")), str(p)
    text = db.sky_toml(colouring)
    if text is None:
        raise DatabaseError("the database has no colouring to take the sky from; give --sky SKY.toml", db.path)
    return tomllib.loads(text), None


def _scene_place(db):
    from skypoint.sky.place import ScenePlace

    return ScenePlace(tuple(float(v) for v in db.origin), db.crs)


def sky_at(template: dict, when: dt.datetime, place, source: str | None = None):
    """The template sky with its [sun] at `when`: a sun given by angles takes
    the time instead; InputError (naming the instant) where that sky cannot be."""
    from skypoint.sky.spec import sky_from_dict

    where = source or "the database's sky"
    if "sun" not in template:
        raise InputError("the sky has no [sun] to move; give --sky SKY.toml with a [sun] "
                         "direct_normal_illuminance", source or "--sky")
    data = copy.deepcopy(template)
    sun = data["sun"]
    sun.pop("altitude", None)
    sun.pop("azimuth", None)
    if "latitude" not in sun and getattr(place, "crs", None) is None:
        raise InputError(f"{where} gives the sun by angles and the database has no CRS to place it: give --sky "
                         "SKY.toml with latitude and longitude in [sun]", source or "--sky")
    sun["time"] = when
    try:
        return sky_from_dict(data, source, place)
    except InputError as exc:
        raise InputError(f"at {clock_time(when)}: {exc.message}", exc.path or "--times", exc.line) from None


def study_skies(template: dict, instants: list[dt.datetime], place, source: str | None = None) -> list:
    """The sky of every instant (all built before a frame is drawn, so bad input writes nothing)."""
    return [sky_at(template, t, place, source) for t in instants]


def study_exposure(skies: list, stops: float = 0.0) -> float:
    """The study's one exposure: the brightest instant's (the smallest
    tonemap.exposure_for_sky), so later and earlier ones are darker."""
    from skypoint.points.tonemap import exposure_for_sky

    return min(exposure_for_sky(s, stops) for s in skies)


def clock_time(when: dt.datetime) -> str:
    """'2026-03-21 09:15 +01:00': local time with its UTC offset."""
    offset = when.strftime("%z") or "+0000"
    return f"{when:%Y-%m-%d %H:%M} {offset[:3]}:{offset[3:5]}"


def clock_text(when: dt.datetime, sky) -> str:
    """The corner text: the local time, and below it the sun's altitude and grid azimuth."""
    sun = sky.sun
    where = "" if sun is None else f"\nsun {sun.altitude_deg:.1f} deg up, azimuth {sun.azimuth_deg:.1f} deg"
    return clock_time(when) + where


def draw_clock(image: np.ndarray, text: str) -> np.ndarray:
    """image (h, w, 3) uint8 with `text` in white on a dark box at its top-left
    corner, the text's height a fixed share of the frame's."""
    from PIL import Image, ImageDraw, ImageFont

    pad = defaults.STUDY.clock_margin_px
    size = max(defaults.STUDY.clock_min_px, round(image.shape[0] * defaults.STUDY.clock_height_share))
    img = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:   # Pillow < 10.1: the fixed bitmap font
        font = ImageFont.load_default()
    x0, y0, x1, y1 = draw.textbbox((2 * pad, 2 * pad), text, font=font)
    draw.rectangle((x0 - pad, y0 - pad, x1 + pad, y1 + pad), fill=(0, 0, 0))
    draw.text((2 * pad, 2 * pad), text, fill=(255, 255, 255), font=font)
    return np.asarray(img, np.uint8)


@dataclass(frozen=True)
class StudyPoints:
    """The database's points for relighting, in the cloud's (drawing) order:
    the cloud, stored visibility (N, bytes) uint8, unit normals, linear albedo."""

    cloud: object
    vis: np.ndarray
    normals: np.ndarray
    albedo: np.ndarray
    basis: object


def read_study_points(db, require_visibility) -> StudyPoints:
    """The points, normals, albedo and sky-cell visibility of every chunk.
    require_visibility(db) -> its SkyBasis, a DatabaseError (saying
    `skypoint visibility DB` adds it) without visibility."""
    from skypoint.db.codec import decode_octahedral
    from skypoint.geometry.morton import morton_order
    from skypoint.light.sky_basis import COLUMN
    from skypoint.points.cloud import CHUNK_POINTS, join_clouds, lod_order, make_cloud

    basis = require_visibility(db)
    names = ("position", "normal_oct", "albedo", "footprint", COLUMN)
    eyes = db.camera_path().eyes.astype(np.float32)
    clouds, vis, nrm, alb = [], [], [], []
    # chunk by chunk, each in its own Morton and LOD order, joined in chunk order: the cloud
    # cloud_from_database and streaming playback make, so the study draws the frames export draws
    for cid, k, n, _ in db.chunks():
        cols = db.read_chunk_columns(cid, n, names)
        normals = decode_octahedral(cols["normal_oct"])
        cloud = make_cloud(cols["position"], np.zeros((n, 3), np.float32), cols["footprint"], np.zeros(n, np.float32),
                           normals, np.broadcast_to(eyes[k], (n, 3)),
                           max_splat_px=min(db.max_splat_px, defaults.POINTS.max_splat_px),
                           max_elongation=db.surfel_max_elongation)
        order = morton_order(np.asarray(cols["position"], np.float32), quantise="divide")[lod_order(n, CHUNK_POINTS)]
        if not np.array_equal(cloud.position, np.asarray(cols["position"], np.float32)[order]):
            raise RuntimeError("the study's point order is not the cloud's (make_cloud changed its sort)")
        clouds.append(cloud)
        vis.append(cols[COLUMN][order])
        nrm.append(normals[order])
        alb.append(np.asarray(cols["albedo"], np.float32)[order])
    return StudyPoints(join_clouds(clouds), np.ascontiguousarray(np.concatenate(vis)), np.concatenate(nrm),
                       np.concatenate(alb), basis)


def drawn_points(cloud, view) -> np.ndarray:
    """(N,) bool: the points of the chunks `view` can draw (every point of them, no LOD cut)."""
    from skypoint.points.view import lod_chunks

    area, axis_area = cloud.chunk_area()
    vis, _ = lod_chunks(cloud.chunk_bounds, cloud.chunk_counts, area, axis_area, view, None)
    mask = np.zeros(cloud.n_points, bool)
    for c in np.asarray(vis, np.int64):
        mask[cloud.chunk_start[c]:cloud.chunk_start[c + 1]] = True
    return mask


def relit_cloud(points: StudyPoints, sky, rays, mask: np.ndarray | None = None):
    """The cloud with its rgb and lux under `sky` (relight_kernel), the sun's
    shadow ray cast for the `mask` points only (None: all)."""
    from skypoint.light.relight_kernel import relight_points, sky_light
    from skypoint.light.sky_visibility import sun_visible

    cloud = points.cloud
    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    lit = None
    if sun is not None:
        lit = np.zeros(cloud.n_points, np.uint8)
        idx = np.arange(cloud.n_points) if mask is None else np.flatnonzero(mask)
        if len(idx):
            lit[idx] = sun_visible(rays(), cloud.position[idx].astype(np.float64), points.normals[idx], sun)
    sky_lux, sun_lux, rgb = relight_points(points.vis, points.normals, points.albedo, sky_light(sky, points.basis),
                                           lit)
    return dataclasses.replace(cloud, rgb=rgb, lux=sky_lux + sun_lux)


def export_study(db_path: str | Path, out: str | Path, times: str, step: str | None = None,
                 frame: int | None = None, frames: str | None = None, sky_file: str | None = None,
                 colouring: str | None = None, fmt: str = "mp4", stops: float = 0.0, method: str = "auto",
                 clock: bool = True, progress: bool = True, ctx=None, *, require_visibility: Callable,
                 database_scene: Callable) -> tuple[ExportResult, StudyPlan]:
    """Write the shadow study of the database at `db_path` to `out` (mp4, png
    frames or exr frames, as export_frames) and return what was written and
    the frame/instant pairing. require_visibility(db) -> SkyBasis and
    database_scene(db) -> Scene: skypoint.preprocess.visibility's (the
    render tier may not import the preprocess one; the CLI passes them)."""
    from tqdm import tqdm

    from skypoint.camera.view import View
    from skypoint.db import open_database
    from skypoint.gl.context import shared_context
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.sky import sky_map
    from skypoint.render.export import parse_frames
    from skypoint.render.frames_io import FrameSink, check_format

    t0 = time.perf_counter()
    out = Path(out)
    fmt = check_format(fmt, out)
    when = study_instants(times, step or defaults.STUDY.step)
    if frame is not None and frames is not None:
        raise InputError("give --frame K (every instant at one frame) or --frames A:B, not both", "--frames")
    if not Path(db_path).is_file():
        raise DatabaseError("no such database", db_path)
    with open_database(db_path, mode="r") as db:
        if db.n_points == 0:
            raise DatabaseError("the database has no points yet (run skypoint preprocess)", db_path)
        path = db.camera_path()
        plan = plan_study(path.n_frames, len(when), frame,
                          None if frames is None else parse_frames(frames, path.n_frames))
        template, source = _sky_template(db, sky_file, colouring)
        place = _scene_place(db)
        skies = study_skies(template, when[:len(plan.pairs)], place, source)
        points = read_study_points(db, require_visibility)
        engine = {}

        def rays():
            if "rays" not in engine:
                from skypoint.light.rays import ray_caster

                engine["rays"] = ray_caster(database_scene(db))
            return engine["rays"]

        k_exp = study_exposure(skies, stops)
        ctx = ctx or shared_context()
        sink = FrameSink(out, fmt, path.fps, path.resolution)
        bar = tqdm(plan.pairs, desc=f"study {out.name}", unit="frame", disable=not progress, leave=False)
        with sink:
            for n_done, (k, i) in enumerate(bar):
                view = View.from_path(path, k)
                cloud = relit_cloud(points, skies[i], rays, drawn_points(points.cloud, view))
                renderer = make_point_renderer(ctx, cloud, path.resolution, sky_map(skies[i]), method)
                try:
                    if fmt == "exr":
                        image = renderer.render(view, k_exp)
                        sink.linear(n_done, image.linear, image.lux)
                        continue
                    srgb = renderer.render_srgb(view, k_exp)
                finally:
                    renderer.release()
                sink.srgb(n_done, draw_clock(srgb, clock_text(when[i], skies[i])) if clock else srgb)
    return ExportResult(out, len(plan.pairs), time.perf_counter() - t0), plan
