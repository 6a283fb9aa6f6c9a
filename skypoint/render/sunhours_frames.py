"""`export --by sunhours`: the flythrough with each point in the false colour
of its hours of direct sun (a `skypoint sunhours` .npz) and a scale bar in
hours (docs/sunhours.md#export).

The points keep their surfels and order; only their colour changes: the
palette's sRGB decoded to linear and drawn at exposure 1, so the renderer's
sRGB encoding gives the palette back. The lux of an EXR frame is the hours.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from skypoint import defaults
from skypoint.errors import DatabaseError, InputError
from skypoint.render.export import PlaybackSource
from skypoint.render.falsecolour import LEGEND_WIDTH, FalseColourScale, legend_strip, palette

#: Farthest (m) a point of the hours file may lie from the database's point of the same index:
#: the file stores float64 world positions, the database float32 local ones (~1e-4 m at 1 km).
POSITION_MATCH_M = 0.01


def hours_scale(hours: np.ndarray, maximum: float | None = None) -> FalseColourScale:
    """Hours from 0 to `maximum` (default: the largest value rounded up to a
    whole hour): one legend step an hour up to 12 h, else ten steps."""
    top = float(maximum) if maximum is not None else max(1.0, math.ceil(float(np.max(hours, initial=0.0)) - 1e-6))
    if not (math.isfinite(top) and top > 0):
        raise InputError(f"the scale's top must be a positive number of hours, got {maximum}", "--scale")
    whole = float(top).is_integer() and top <= 12
    return FalseColourScale(maximum=top, steps=int(top) if whole else 10)


def read_hours(hours_file: str | Path, db) -> np.ndarray:
    """The `hours` of a `skypoint sunhours` .npz, checked to be the database's
    points in their order (count and positions)."""
    path = Path(hours_file)
    if not path.is_file():
        raise InputError("no such file" if not path.exists() else "not a file", path)
    try:
        with np.load(path) as f:
            hours, position = np.asarray(f["hours"], np.float32), np.asarray(f["position"], np.float64)
    except KeyError as exc:
        raise InputError(f"not a skypoint sunhours file: no {exc.args[0]!r} array", path) from None
    except Exception as exc:
        raise InputError(f"not a readable .npz: {exc}", path) from None
    n = db.n_points
    if len(hours) != n or position.shape != (n, 3):
        raise InputError(f"holds {len(hours)} points, the database {n}; run skypoint sunhours on this database "
                         "again", path)
    stored = db.read(("position",))["position"].astype(np.float64) + np.asarray(db.origin, np.float64)
    far = float(np.max(np.abs(stored - position), initial=0.0))
    if far > POSITION_MATCH_M:
        raise InputError(f"its points are not the database's (up to {far:.3g} m apart); run skypoint sunhours on "
                         "this database again", path)
    if not np.all(np.isfinite(hours)) or (hours < 0).any():
        raise InputError("hours must be finite and >= 0", path)
    return hours


def sunhours_source(db_path: str | Path, hours_file: str | Path,
                    maximum: float | None = None) -> tuple[PlaybackSource, FalseColourScale]:
    """A PlaybackSource of the database's points coloured by their hours, and the scale it used."""
    from skypoint.db import open_database
    from skypoint.points.cloud import make_cloud
    from skypoint.scene.ply_gltf import srgb_to_linear

    with open_database(db_path, mode="r") as db:
        if db.n_points == 0:
            raise DatabaseError("the database has no points yet (run skypoint preprocess)", db_path)
        hours = read_hours(hours_file, db)
        data = db.read(("position", "normal", "footprint", "frame"))
        path = db.camera_path()
        eyes = path.eyes.astype(np.float32)[np.asarray(data.pop("frame"), np.int64)]
        scale = hours_scale(hours, maximum)
        rgb = srgb_to_linear(palette(scale.normalise(hours))).astype(np.float32)
        cloud = make_cloud(data["position"], rgb, data["footprint"], hours, data["normal"], eyes,
                           max_splat_px=min(db.max_splat_px, defaults.POINTS.max_splat_px),
                           max_elongation=db.surfel_max_elongation)
        done = db.frames_done
    return PlaybackSource(cloud, path, None, str(db_path), done), scale


def legend_overlay(scale: FalseColourScale):
    """image (h, w, 3) uint8 -> the same with the hours legend over its right edge."""
    def draw(image: np.ndarray) -> np.ndarray:
        h, w = image.shape[:2]
        out = np.array(image, copy=True)
        strip = legend_strip(scale, h, "hours")[:, :min(LEGEND_WIDTH, w)]
        out[:, w - strip.shape[1]:] = strip
        return out
    return draw
