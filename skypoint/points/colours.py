"""Where a resident chunk's colours come from (streaming playback,
skypoint.points.stream): one small interface, so the stored colouring (the
default) and a live relighter (colours recomputed for a new light) plug in
the same way. No GL here.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np


class ChunkColours(Protocol):
    """The colours of chunk `chunk` under the current light.

    colours: (rgb (n, 3) float32 linear cd/m^2, lux (n,) float32) of the
    chunk's n points in stored order, read through `db` (the calling
    thread's own read-only connection). version: a number that changes when
    the light does; invalidate: say the light changed, so every resident
    chunk is coloured again (the streamer compares versions)."""

    version: int

    def colours(self, db, chunk: int, n: int) -> tuple[np.ndarray, np.ndarray]: ...

    def invalidate(self) -> None: ...


class StoredColours:
    """The stored colouring's rgb and lux (sky + sun): colouring, its key or
    id (None: the latest complete one)."""

    def __init__(self, colouring: str | None = None):
        self.colouring = colouring
        self.version = 0
        self._ids: dict[int, int] = {}  # colouring id by connection (each thread has its own)

    def colours(self, db, chunk: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        key = id(db)
        if key not in self._ids:
            self._ids[key] = db.colouring_id(self.colouring)
        light = db.read_chunk_light(self._ids[key], chunk, n)
        return light["rgb"], light["sky_lux"] + light["sun_lux"]

    def invalidate(self) -> None:
        self.version += 1
