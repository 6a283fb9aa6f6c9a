"""A small synthetic coloured database along the townscape's path, for the streaming tests."""
from __future__ import annotations

import dataclasses
from pathlib import Path


def make_stream_db(folder: Path, n_points: int = 600_000, frames: int = 40, resolution=(160, 90),
                   name: str = "s.db", only: range | None = None) -> Path:
    """The townscape's first `frames` frames at `resolution` (every second
    one), n_points synthesised on its triangles within 60 m of the path
    (skypoint.testing.stream_db); only: the frames whose chunks are written."""
    from skypoint.samples.townscape import townscape_sample
    from skypoint.testing.stream_db import write_synthetic_database

    s = townscape_sample()
    p = dataclasses.replace(s.path, eyes=s.path.eyes[:2 * frames:2], targets=s.path.targets[:2 * frames:2],
                            resolution=tuple(resolution))
    db = folder / name
    write_synthetic_database(db, s.scene, p, s.sky_toml, n_points, reach_m=60.0, frames=only)
    return db
