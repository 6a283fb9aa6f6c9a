"""Scene files to a Scene: readers chosen by extension from one table; an
unknown extension is an error listing the known ones. Readers give world
coordinates (origin zero); load_scene picks one origin for all the files
(skypoint.scene.core.pick_origin) and makes the vertices local to it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from skypoint.errors import InputError
from skypoint.scene import obj, ply_gltf
from skypoint.scene.core import Scene, clean_scene, combine_scenes, common_crs, pick_origin, with_origin

Reader = Callable[[Path], Scene]
#: Scene readers by file extension (lower case, with the dot): each reader
#: module's own table, merged (an import for its side effects registers nothing).
READERS: dict[str, Reader] = {**obj.READERS, **ply_gltf.READERS}


def register_reader(*extensions: str) -> Callable[[Reader], Reader]:
    """Register a scene reader for file extensions (lower case, with the dot)."""

    def wrap(fn: Reader) -> Reader:
        for ext in extensions:
            READERS[ext] = fn
        return fn

    return wrap


def known_extensions() -> list[str]:
    return sorted(READERS)


def load_scene(paths: str | Path | Sequence[str | Path], origin: Sequence[float] | None = None) -> Scene:
    """Read one or more scene files into one Scene (vertices in metres, z up,
    local to Scene.origin; Scene.crs the CRS they share).

    origin: the world point to make the vertices local to (a terrain read
    apart from its buildings takes theirs); None picks one (pick_origin).
    Drops degenerate triangles with a warning giving their count; raises
    InputError naming the file for a missing file, unknown extension,
    malformed content, NaN/inf vertices, an empty scene, or files in two
    different CRSs (naming both).
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise InputError("no scene file given")
    parts = []
    for p in map(Path, paths):
        if not p.is_file():
            raise InputError("no such file" if not p.exists() else "not a file", p)
        reader = READERS.get(p.suffix.lower())
        if reader is None:
            raise InputError(f"unknown scene extension '{p.suffix}'; known: {', '.join(known_extensions())}", p)
        parts.append(clean_scene(reader(p), p))
    common_crs(parts)
    chosen = pick_origin(parts) if origin is None else tuple(float(x) for x in np.asarray(origin, np.float64))
    return combine_scenes([with_origin(s, chosen) for s in parts])
