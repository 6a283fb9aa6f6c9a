"""Reading sensor points and writing illuminance results (`skypoint illuminance`).

IN.npz: points (N, 3), normals (N, 3) and, for LOD, distance, footprint and
cos_view (N,) together. OUT.npz: sky_lux, sun_lux (N,) lux, elements_used
(N,) int32, sky_rgb (N, 3); written to a temporary file in the same folder and
renamed, so a failed run leaves nothing half-written.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from skypoint.errors import InputError, OutputError
from skypoint.light.inputs import check_lod, check_points
from skypoint.light.result import Illuminance, LodInputs

LOD_ARRAYS = ("distance", "footprint", "cos_view")


def read_points(path: str | Path) -> tuple[np.ndarray, np.ndarray, LodInputs | None]:
    """points, unit normals and LodInputs (None when IN.npz has no LOD arrays)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file" if not path.exists() else "not a file", path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"not a readable .npz file ({exc})", path) from None
    missing = [k for k in ("points", "normals") if k not in arrays]
    if missing:
        raise InputError(f"missing array(s) {', '.join(repr(k) for k in missing)}; "
                         f"found: {', '.join(sorted(arrays)) or 'none'}", path)
    points, normals = check_points(arrays["points"], arrays["normals"], str(path))
    present = [k for k in LOD_ARRAYS if k in arrays]
    if present and len(present) != len(LOD_ARRAYS):
        absent = [k for k in LOD_ARRAYS if k not in arrays]
        raise InputError(f"LOD needs {', '.join(LOD_ARRAYS)} together; missing {', '.join(absent)}", path)
    lod = LodInputs(*(arrays[k] for k in LOD_ARRAYS)) if present else None
    return points, normals, check_lod(lod, len(points), str(path))


def write_result(path: str | Path, result: Illuminance, indirect_lux: np.ndarray | None = None) -> None:
    """Write OUT.npz atomically (temporary file + rename); indirect_lux (N,)
    lux of interreflection (zeros when None: direct light only)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError("the output folder does not exist", path)
    from skypoint.atomic import PartialFile, verify_npz

    indirect = np.zeros(len(result)) if indirect_lux is None else np.asarray(indirect_lux, np.float64)
    with PartialFile(path, verify_npz(["sky_lux", "sun_lux", "indirect_lux", "elements_used", "sky_rgb"])) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, sky_lux=result.sky_lux, sun_lux=result.sun_lux, indirect_lux=indirect,
                     elements_used=result.elements_used.astype(np.int32), sky_rgb=result.sky_rgb)
