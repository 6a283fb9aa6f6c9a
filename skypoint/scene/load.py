"""Scene files to a Scene: readers chosen by extension from one table; an
unknown extension is an error listing the known ones. Readers give world
coordinates (origin zero); load_scene picks one origin for all the files
(skypoint.scene.core.pick_origin) and makes the vertices local to it.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from skypoint.errors import InputError
from skypoint.scene import citygml, cityjson, obj, ply_gltf
from skypoint.scene.city import read_bytes_stream
from skypoint.scene.core import Scene, clean_scene, combine_scenes, pick_origin, with_origin

Reader = Callable[[Path], Scene]
#: City readers also take lod= (the CityJSON/CityGML level of detail to read).
CITY_READERS = {cityjson.read_cityjson, citygml.read_citygml}


def _read_gz(path: Path, lod: str | None = None) -> Scene:
    """A .gz: the reader of the name without .gz; for a name that says nothing
    (x.gz), the content's first byte ('{' CityJSON, '<' CityGML)."""
    inner = Path(path.name[:-3]).suffix.lower()
    reader = READERS.get(inner) if inner != ".gz" else None
    if reader is None:
        try:
            with read_bytes_stream(path) as f:
                head = f.read(256).lstrip()
        except (EOFError, OSError) as exc:
            raise InputError(f"cannot read the gzip stream ({exc})", path) from None
        reader = {b"{"[0]: cityjson.read_cityjson, b"<"[0]: citygml.read_citygml}.get(head[0] if head else None)
        if reader is None:
            raise InputError(f"unknown compressed scene '{path.name}'; known: "
                             f"{', '.join(e + '.gz' for e in sorted(set(READERS) - {'.gz'}))}", path)
    return _call(reader, path, lod)


#: Scene readers by file extension (lower case, with the dot): each reader
#: module's own table, merged (an import for its side effects registers nothing).
#: ".gz" picks by the name inside.
READERS: dict[str, Reader] = {**obj.READERS, **ply_gltf.READERS, **cityjson.READERS, **citygml.READERS,
                              ".gz": _read_gz}
CITY_READERS.add(_read_gz)


def _call(reader: Reader, path: Path, lod: str | None, materials: dict | None = None) -> Scene:
    """One file through its reader: lod to the city readers, then the materials' albedo per class."""
    scene = reader(path, lod=lod) if reader in CITY_READERS else reader(path)
    if materials:
        from skypoint.scene.materials import apply_materials

        scene = apply_materials(scene, materials)
    return scene


def register_reader(*extensions: str) -> Callable[[Reader], Reader]:
    """Register a scene reader for file extensions (lower case, with the dot)."""

    def wrap(fn: Reader) -> Reader:
        for ext in extensions:
            READERS[ext] = fn
        return fn

    return wrap


def known_extensions() -> list[str]:
    return sorted(READERS)


def load_scene(paths: str | Path | Sequence[str | Path], lod: str | None = None, materials=None,
               origin: Sequence[float] | None = None) -> Scene:
    """Read one or more scene files into one Scene (vertices in metres, z up,
    local to Scene.origin; Scene.crs the CRS they share).

    lod: the CityJSON/CityGML level of detail to read (default each object's
    highest); materials: a materials TOML (or its {class: albedo}) giving the
    albedo per class (skypoint/scene/materials.py); origin: the world point to
    make the vertices local to (a terrain read apart from its buildings takes
    theirs); None picks one (pick_origin).

    Drops degenerate triangles with a warning giving their count; raises
    InputError naming the file for a missing file, unknown extension,
    malformed content, NaN/inf vertices, an empty scene, or files in two
    different CRSs (naming both).
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise InputError("no scene file given")
    if isinstance(materials, (str, Path)):   # the materials file read once for every scene file
        from skypoint.scene.materials import load_materials

        materials = load_materials(materials)
    parts = []
    for p in map(Path, paths):
        if not p.is_file():
            raise InputError("no such file" if not p.exists() else "not a file", p)
        reader = READERS.get(p.suffix.lower())
        if reader is None:
            raise InputError(f"unknown scene extension '{p.suffix}'; known: {', '.join(known_extensions())}", p)
        with warnings.catch_warnings(record=True) as seen:   # numpy's and the readers' warnings name the file
            warnings.simplefilter("always")
            parts.append(clean_scene(_call(reader, p, lod, materials), p))
        for w in seen:
            text = str(w.message)
            warnings.warn(text if text.startswith(str(p)) else f"{p}: {text}", w.category, stacklevel=2)
    chosen = pick_origin(parts) if origin is None else tuple(float(x) for x in np.asarray(origin, np.float64))
    return combine_scenes([with_origin(s, chosen) for s in parts])
