"""`skypoint points`: a database's points in world coordinates (the stored
local positions plus the database's origin) as .npz (every contract field,
float64 `position`), .ply (binary, double x/y/z, float normals, sRGB uchar
colours and the per-point values) or .las/.laz (LAS 1.4 point format 7, 1 mm
steps, the CRS as WKT, the per-point values as extra bytes) so GIS and point
cloud tools open the points in place.

Written chunk by chunk (one stored chunk in memory at a time) to a temporary
file beside the output, read back and renamed into place: nothing
half-written remains (skypoint.atomic)."""
from __future__ import annotations

import contextlib
import warnings
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from skypoint.atomic import Incomplete, PartialFile, verify_npz
from skypoint.db.store import PointDatabase
from skypoint.errors import InputError, OutputError

POINT_EXPORT_FIELDS = ("position", "normal", "albedo", "triangle", "frame", "nearest_distance", "footprint")
COLOUR_EXPORT_FIELDS = ("sky_lux", "sun_lux", "indirect_lux", "rgb", "elements_used")
FORMATS = (".npz", ".ply", ".las", ".laz")
#: LAS coordinate step (m): a millimetre, past the float32 points' own precision near the origin.
LAS_SCALE_M = 0.001
#: LAS 1.4 point format with RGB (and GPS time, left zero); formats 6-10 carry the CRS as WKT.
LAS_POINT_FORMAT = 7
#: Per-point values written beside positions and colours in .ply and .las/.laz
#: (the colour ones only when the database is coloured).
PLY_VALUES = (("nearest_distance", "float"), ("footprint", "float"), ("frame", "int"), ("triangle", "int"))
PLY_COLOUR_VALUES = (("sky_lux", "float"), ("sun_lux", "float"), ("indirect_lux", "float"))
PLY_NUMPY = {"float": "<f4", "double": "<f8", "int": "<i4", "uchar": "u1"}

Chunks = Callable[[tuple[str, ...]], Iterator[dict[str, np.ndarray]]]


def export_points(db: PointDatabase, out: str | Path, colouring: str | None = None,
                  extra: dict[str, np.ndarray] | None = None, npz_fields: tuple[str, ...] | None = None) -> int:
    """Write the points of `db` to `out` (.npz, .ply, .las or .laz) in world
    coordinates; returns the count. extra: more per-point float values (n,)
    in this order (skypoint sunhours' `hours`), written beside the stored
    ones; npz_fields: the stored fields a .npz gets (default all)."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"unknown points format '{out.suffix}'; use one of {', '.join(FORMATS)}", out)
    if not out.parent.is_dir():
        raise OutputError("cannot write: the folder does not exist", out)
    if suffix == ".laz":
        check_laz(out)
    coloured = colouring is not None or any(c["completed"] for c in db.colourings())
    fields = POINT_EXPORT_FIELDS + (COLOUR_EXPORT_FIELDS if coloured else ())
    # the chunks committed now (frames commit in order: a writer adds later frames only)
    rows = db.chunks()
    frames = range(max((r[1] for r in rows), default=-1) + 1)
    n = sum(r[2] for r in rows)
    origin = np.asarray(db.origin, np.float64)
    extra = {name: np.asarray(v, np.float32).reshape(-1) for name, v in (extra or {}).items()}
    for name, v in extra.items():
        if len(v) != n:
            raise Incomplete(f"{len(v)} values of {name} for {n} points (the database changed while it was read)")
    if npz_fields is not None:
        fields = tuple(npz_fields)

    def chunks(names: tuple[str, ...]) -> Iterator[dict[str, np.ndarray]]:
        stored = tuple(name for name in names if name not in extra) or ("frame",)
        start = 0
        for part in db.iter_chunks(stored, colouring, frames):
            m = len(next(iter(part.values())))
            if "position" in part:
                part["position"] = part["position"].astype(np.float64) + origin
            for name in names:
                if name in extra:
                    part[name] = extra[name][start:start + m]
            start += m
            yield part

    with _warnings_named(out):
        if suffix == ".npz":
            fields = fields + tuple(extra)
            with PartialFile(out, verify_npz(list(fields))) as tmp:
                _write_npz(tmp, n, fields, chunks)
        elif suffix == ".ply":
            colours = _colours(db, coloured, colouring)
            values = PLY_VALUES + (PLY_COLOUR_VALUES if coloured else ()) + tuple((name, "float") for name in extra)
            with PartialFile(out, verify_ply(n)) as tmp:
                write_ply(tmp, n, values, chunks, colours)
        else:
            colours = _colours(db, coloured, colouring)
            values = tuple(name for name, _ in PLY_VALUES if name != "triangle") + \
                (tuple(name for name, _ in PLY_COLOUR_VALUES) if coloured else ()) + tuple(extra)
            with PartialFile(out, verify_las(n)) as tmp:
                _write_las(tmp, db, origin, values, chunks, colours, suffix == ".laz")
    return n


@contextlib.contextmanager
def _warnings_named(out: Path):
    """numpy's warnings (NaN in a tone map ...) re-issued naming the output."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        yield
    for w in seen:
        warnings.warn(f"{out}: {w.message}", w.category, stacklevel=3)


def _colours(db: PointDatabase, coloured: bool, colouring: str | None):
    """(fields it needs, chunk -> (n, 3) uint8 sRGB): the tone-mapped colour
    (one exposure for the whole sky) or, uncoloured, the albedo."""
    from skypoint.points import tonemap

    if coloured:
        k = tonemap.exposure_for_sky(db.sky(colouring))
        return ("rgb",), lambda part: _to_uchar(tonemap.linear_to_srgb(tonemap.tone_map(part["rgb"], k)))
    return ("albedo",), lambda part: _to_uchar(tonemap.linear_to_srgb(part["albedo"]))


def _to_uchar(c: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.nan_to_num(np.asarray(c, np.float64), nan=0.0) * 255.0), 0, 255).astype(np.uint8)


# --- .npz ------------------------------------------------------------------
def _write_npz(tmp: Path, n: int, fields: tuple[str, ...], chunks: Chunks) -> None:
    """np.savez's layout (one uncompressed .npy per field), each array streamed
    from the chunks: one field's chunk in memory at a time."""
    import zipfile

    from skypoint.db.store import _empty

    with open(tmp, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
        for name in fields:
            parts = chunks((name,))
            first = next(parts, None)
            sample = first[name] if first is not None else _empty(name)
            if name == "position":
                sample = sample.astype(np.float64)
            shape = (n,) + sample.shape[1:]
            with z.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array_header_1_0(
                    fh, {"descr": np.lib.format.dtype_to_descr(sample.dtype), "fortran_order": False, "shape": shape})
                written = 0
                for part in ([first] if first is not None else []):
                    fh.write(np.ascontiguousarray(part[name], sample.dtype).tobytes())
                    written += part[name].shape[0]
                for part in parts:
                    fh.write(np.ascontiguousarray(part[name], sample.dtype).tobytes())
                    written += part[name].shape[0]
            if written != n:
                raise Incomplete(f"{written} of {n} points of {name} (the database changed while it was read)")


# --- .ply ------------------------------------------------------------------
def ply_dtype(values: tuple[tuple[str, str], ...]) -> np.dtype:
    """The row of skypoint's binary PLY: double x/y/z, float normals, uchar colours, then `values`."""
    cols = [(c, "<f8") for c in ("x", "y", "z")] + [(c, "<f4") for c in ("nx", "ny", "nz")]
    cols += [(c, "u1") for c in ("red", "green", "blue")] + [(name, PLY_NUMPY[t]) for name, t in values]
    return np.dtype(cols)


def ply_header(n: int, values: tuple[tuple[str, str], ...]) -> bytes:
    props = [("double", c) for c in "xyz"] + [("float", c) for c in ("nx", "ny", "nz")]
    props += [("uchar", c) for c in ("red", "green", "blue")] + [(t, name) for name, t in values]
    lines = ["ply", "format binary_little_endian 1.0", "comment skypoint points, world coordinates (m)",
             f"element vertex {n}"] + [f"property {t} {name}" for t, name in props] + ["end_header"]
    return ("\n".join(lines) + "\n").encode("ascii")


def write_ply(tmp: Path, n: int, values: tuple[tuple[str, str], ...], chunks: Chunks, colours) -> None:
    """A binary little-endian PLY written chunk by chunk (open3d, CloudCompare
    and PDAL read it; open3d's own writer keeps float positions only)."""
    need, colour_of = colours
    dtype = ply_dtype(values)
    names = ("position", "normal") + need + tuple(name for name, _ in values)
    written = 0
    with open(tmp, "wb") as f:
        f.write(ply_header(n, values))
        for part in chunks(tuple(dict.fromkeys(names))):
            m = part["position"].shape[0]
            row = np.empty(m, dtype)
            for i, c in enumerate("xyz"):
                row[c] = part["position"][:, i]
            for i, c in enumerate(("nx", "ny", "nz")):
                row[c] = part["normal"][:, i]
            rgb = colour_of(part)
            for i, c in enumerate(("red", "green", "blue")):
                row[c] = rgb[:, i]
            for name, _ in values:
                row[name] = part[name]
            f.write(row.tobytes())
            written += m
    if written != n:
        raise Incomplete(f"{written} of {n} points (the database changed while it was read)")


#: Bytes per value of each PLY scalar type.
PLY_TYPES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
             "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def verify_ply(n: int):
    """A verifier of a binary PLY of `n` vertices: its header parses, says n,
    and the file is exactly header + n rows long (a writer cut short on a
    full disk may not say so)."""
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


# --- .las / .laz ------------------------------------------------------------
def check_laz(out: Path) -> None:
    """InputError when laspy has no LAZ compressor (lazrs or laszip)."""
    import laspy

    if not laspy.LazBackend.detect_available():
        raise InputError("LAZ is not available: no LAZ compressor for laspy (pip install 'laspy[lazrs]'); "
                         "write .las instead", out)


def las_header(origin: np.ndarray, crs: str | None, values: tuple[str, ...]):
    """A LAS 1.4 header: point format 7, 1 mm steps with the offset at the
    origin rounded to whole metres, the CRS as a WKT VLR, `values` (and the
    normal) as extra bytes."""
    import laspy

    header = laspy.LasHeader(point_format=LAS_POINT_FORMAT, version="1.4")
    header.scales = np.full(3, LAS_SCALE_M)
    header.offsets = np.round(origin)
    header.add_extra_dims([laspy.ExtraBytesParams(name=c, type=np.float32, description="unit normal")
                           for c in ("NormalX", "NormalY", "NormalZ")])
    kinds = {"frame": np.int32, "triangle": np.int32}
    header.add_extra_dims([laspy.ExtraBytesParams(name=v, type=kinds.get(v, np.float32), description=LAS_ABOUT[v])
                           for v in values])
    if crs is not None:
        import pyproj

        header.add_crs(pyproj.CRS.from_user_input(crs))
    return header


#: The extra bytes' descriptions (at most 32 characters each).
LAS_ABOUT = {"nearest_distance": "nearest approach to path (m)", "footprint": "surfel footprint (m^2)",
             "frame": "frame that acquired it", "triangle": "scene triangle index",
             "sky_lux": "illuminance from the sky (lx)", "sun_lux": "illuminance from the sun (lx)",
             "hours": "hours of direct sun (h)", "indirect_lux": "interreflected illuminance (lx)"}


def _write_las(tmp: Path, db: PointDatabase, origin: np.ndarray, values: tuple[str, ...], chunks: Chunks, colours,
               compress: bool) -> None:
    import laspy

    need, colour_of = colours
    header = las_header(origin, db.crs, values)
    names = ("position", "normal") + need + values
    with laspy.open(str(tmp), mode="w", header=header, do_compress=compress) as w:
        for part in chunks(tuple(dict.fromkeys(names))):
            m = part["position"].shape[0]
            pts = laspy.ScaleAwarePointRecord.zeros(m, header=header)
            pts.x, pts.y, pts.z = (part["position"][:, i] for i in range(3))
            rgb = colour_of(part).astype(np.uint16) * 257
            pts.red, pts.green, pts.blue = rgb[:, 0], rgb[:, 1], rgb[:, 2]
            for i, c in enumerate(("NormalX", "NormalY", "NormalZ")):
                pts[c] = part["normal"][:, i]
            for v in values:
                pts[v] = part[v]
            w.write_points(pts)


def verify_las(n: int):
    """A verifier of a LAS/LAZ file of `n` points: laspy reads its header,
    which says n, and every point back (chunk by chunk; a LAZ decompresses
    whole)."""
    def verify(tmp: Path) -> None:
        import laspy

        try:
            with laspy.open(tmp) as r:
                if r.header.point_count != n:
                    raise Incomplete(f"{r.header.point_count} of {n} points in its header")
                got = sum(len(p) for p in r.chunk_iterator(1 << 20))
        except Incomplete:
            raise
        except Exception as exc:      # laspy's errors on a cut file are of many kinds
            raise Incomplete(f"not a whole LAS file: {exc}") from None
        if got != n:
            raise Incomplete(f"{got} of {n} points")
    return verify
