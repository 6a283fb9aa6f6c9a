"""`skypoint points`: a database's points as .npz (every contract field) or
.ply (open3d; sRGB colours, readable by other tools). Written to a temporary
file beside the output, read back and renamed into place: nothing
half-written remains (skypoint.atomic)."""
from __future__ import annotations

import contextlib
import warnings
from pathlib import Path

import numpy as np

from skypoint.atomic import Incomplete, PartialFile, verify_npz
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
    with _warnings_named(out):
        data = db.read(fields, colouring)
        n = int(data["position"].shape[0])
        verify = verify_npz(list(data)) if suffix == ".npz" else verify_ply(n)
        with PartialFile(out, verify) as tmp:
            if suffix == ".npz":
                with open(tmp, "wb") as f:
                    np.savez(f, **data)
            else:
                _write_ply(db, data, coloured, colouring, tmp, out)
    return n


@contextlib.contextmanager
def _warnings_named(out: Path):
    """numpy's warnings (NaN in a tone map ...) re-issued naming the output."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        yield
    for w in seen:
        warnings.warn(f"{out}: {w.message}", w.category, stacklevel=3)


#: Bytes per value of each PLY scalar type.
PLY_TYPES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def verify_ply(n: int):
    """A verifier of a binary PLY of `n` vertices: its header parses, says n,
    and the file is exactly header + n rows long (open3d's writer reports
    success on a full disk)."""
    def verify(tmp: Path) -> None:
        with open(tmp, "rb") as f:
            head = f.read(1 << 16)
        end = head.find(b"end_header\n")
        if not head.startswith(b"ply\n") or end < 0:
            raise Incomplete("no whole PLY header")
        rows, count, row = 0, None, 0
        for line in head[:end].decode("ascii", "replace").splitlines():
            words = line.split()
            if words[:2] == ["element", "vertex"]:
                count, row = int(words[2]), 0
            elif words[:1] == ["element"]:
                if int(words[2]):
                    return      # other elements (faces): counted by no one here
                count = count if count is not None else 0
            elif words[:1] == ["property"] and count is not None and len(words) == 3:
                row += PLY_TYPES.get(words[1], 0)
            elif words[:1] == ["format"] and words[1] == "ascii":
                return          # no fixed row size; the vertex count was checked below
        rows = count or 0
        if rows != n:
            raise Incomplete(f"{rows} of {n} points in its header")
        want = end + len(b"end_header\n") + rows * row
        size = tmp.stat().st_size
        if size != want:
            raise Incomplete(f"{size} of {want} bytes")
    return verify


def _write_ply(db: PointDatabase, data: dict, coloured: bool, colouring: str | None, tmp: Path, out: Path) -> None:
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
    # open3d prints its own (coloured) lines on stdout: quiet, and our verifier speaks
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        ok = o3d.io.write_point_cloud(str(tmp), pc, write_ascii=False)
    if not ok:
        raise OutputError("cannot write: open3d could not write the PLY file", out)
