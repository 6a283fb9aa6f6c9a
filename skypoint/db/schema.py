"""The on-disk layout of a point database: one SQLite file in WAL mode.

    meta(key, value)                 scene/path fingerprints, the path JSON, resolution ...
    chunks(id, frame, n, first_point) one chunk = the points one frame added
    chunk_columns(chunk, name, ...)  one blob per column of a chunk (codec.py)
    chunk_bounds                     R*Tree of each chunk's bounding box (spatial queries)
    frames(frame, points, seconds)   a row per acquired frame, written in the
                                     same transaction as its chunk (crash safety)
    colourings(id, key, ...)         one per (sky fingerprint, LOD settings)
    colour_columns(colouring, chunk, name, ...)  the light of each point chunk

The schema version is both `PRAGMA user_version` and meta 'schema_version';
`PRAGMA application_id` marks the file as a skypoint database.
"""
from __future__ import annotations

SCHEMA_VERSION = 1

#: 'SkyP' as a big-endian int32: `file` and sqlite3 show it as the application id.
APPLICATION_ID = 0x536B7950

DDL = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE chunks(
    id INTEGER PRIMARY KEY,
    frame INTEGER NOT NULL UNIQUE,
    n INTEGER NOT NULL,
    first_point INTEGER NOT NULL);
CREATE TABLE chunk_columns(
    chunk INTEGER NOT NULL REFERENCES chunks(id),
    name TEXT NOT NULL,
    dtype TEXT NOT NULL,
    width INTEGER NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL,
    UNIQUE(chunk, name));
CREATE VIRTUAL TABLE chunk_bounds USING rtree(id, min_x, max_x, min_y, max_y, min_z, max_z);
CREATE TABLE frames(
    frame INTEGER PRIMARY KEY,
    points INTEGER NOT NULL,
    seconds REAL NOT NULL,
    committed TEXT NOT NULL);
CREATE TABLE colourings(
    id INTEGER PRIMARY KEY,
    key TEXT NOT NULL UNIQUE,
    sky_fingerprint TEXT NOT NULL,
    lod INTEGER NOT NULL,
    mu REAL,
    elements INTEGER NOT NULL,
    epsilon REAL,
    sky_toml TEXT NOT NULL,
    backend TEXT NOT NULL,
    created TEXT NOT NULL,
    completed TEXT);
CREATE TABLE colour_columns(
    colouring INTEGER NOT NULL REFERENCES colourings(id),
    chunk INTEGER NOT NULL REFERENCES chunks(id),
    name TEXT NOT NULL,
    dtype TEXT NOT NULL,
    width INTEGER NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL,
    UNIQUE(colouring, chunk, name));
"""

#: Stored point columns: name -> (dtype, width). `frame` is the chunk's frame
#: and `albedo`... are stored as they are; `normal` is octahedral int16.
POINT_COLUMNS: dict[str, tuple[str, int]] = {
    "position": ("<f4", 3),
    "normal_oct": ("<i2", 2),
    "albedo": ("<f4", 3),
    "triangle": ("<i4", 1),
    "footprint": ("<f4", 1),
    "nearest_distance": ("<f4", 1),
    "cos_view": ("<f2", 1),
}

#: Stored colour columns of one colouring. indirect_lux (the light of
#: interreflection, skypoint/light/bounce.py) came later: a colouring
#: without it reads it as 0 (OPTIONAL_COLOUR_COLUMNS).
COLOUR_COLUMNS: dict[str, tuple[str, int]] = {
    "sky_lux": ("<f4", 1),
    "sun_lux": ("<f4", 1),
    "rgb": ("<f4", 3),
    "elements_used": ("<i4", 1),
    "indirect_lux": ("<f4", 1),
}
#: Colour columns a colouring may lack (read as zeros, written as zeros when not given).
OPTIONAL_COLOUR_COLUMNS = ("indirect_lux",)

#: Fields a reader may ask for (the reader API), and which need a colouring.
POINT_FIELDS = ("position", "normal", "albedo", "triangle", "frame", "nearest_distance", "footprint", "cos_view")
COLOUR_FIELDS = ("sky_lux", "sun_lux", "indirect_lux", "lux", "rgb", "elements_used")
FIELDS = POINT_FIELDS + COLOUR_FIELDS
