"""Scene files to a Scene: readers chosen by extension from one table; an
unknown extension is an error listing the known ones.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from skypoint.errors import InputError
from skypoint.scene import obj, ply_gltf
from skypoint.scene.core import Scene, clean_scene, combine_scenes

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


def load_scene(paths: str | Path | Sequence[str | Path]) -> Scene:
    """Read one or more scene files into one Scene (vertices in metres, z up).

    Drops degenerate triangles with a warning giving their count; raises
    InputError naming the file for a missing file, unknown extension,
    malformed content, NaN/inf vertices or an empty scene.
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
    return combine_scenes(parts)
