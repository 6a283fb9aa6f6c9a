"""`skypoint points`: a database's points as .npz (every contract field) or
.ply (open3d; sRGB colours, readable by other tools). Written to a temporary
file beside the output and renamed into place: nothing half-written remains."""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from skypoint.db.store import PointDatabase
from skypoint.errors import InputError, OutputError

POINT_EXPORT_FIELDS = ("position", "normal", "albedo", "triangle", "frame", "nearest_distance", "footprint")
COLOUR_EXPORT_FIELDS = ("sky_lux", "sun_lux", "rgb", "elements_used")
FORMATS = (".npz", ".ply")


def export_points(db: PointDatabase, out: str | Path, colouring: str | None = None) -> int:
    """Write the points of `db` to `out` (.npz or .ply); returns the count."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"unknown points format '{out.suffix}'; use one of {', '.join(FORMATS)}", out)
    if not out.parent.is_dir():
        raise OutputError("cannot write: the folder does not exist", out)
    coloured = colouring is not None or any(c["completed"] for c in db.colourings())
    fields = POINT_EXPORT_FIELDS + (COLOUR_EXPORT_FIELDS if coloured else ())
    data = db.read(fields, colouring)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=suffix, dir=out.parent)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"cannot write ({exc.strerror})", out) from None
    try:
        if suffix == ".npz":
            with open(tmp, "wb") as f:
                np.savez(f, **data)
        else:
            _write_ply(db, data, coloured, colouring, tmp)
        os.replace(tmp, out)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write ({exc.strerror or exc})", out) from None
        raise
    return int(data["position"].shape[0])


def _write_ply(db: PointDatabase, data: dict, coloured: bool, colouring: str | None, tmp: str) -> None:
    import open3d as o3d

    from skypoint.points.tonemap import exposure_for_sky, linear_to_srgb, tone_map

    if coloured:
        colours = linear_to_srgb(tone_map(data["rgb"], exposure_for_sky(db.sky(colouring))))
    else:
        colours = linear_to_srgb(data["albedo"])
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(data["position"].astype(np.float64))
    pc.normals = o3d.utility.Vector3dVector(data["normal"].astype(np.float64))
    pc.colors = o3d.utility.Vector3dVector(np.asarray(colours, np.float64))
    if not o3d.io.write_point_cloud(tmp, pc, write_ascii=False):
        raise OutputError("open3d could not write the PLY file", tmp)
