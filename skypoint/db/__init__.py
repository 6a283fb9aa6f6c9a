"""The point database (paper §4): acquisition along a known camera path, the
nearest approach of every point to it, colouring, and the on-disk store.

    from skypoint.db import open_database, preprocess
    with open_database("city.db") as db:          # "r": read-only, works while preprocess writes
        for chunk in db.iter_chunks(["position", "rgb"]):
            ...

Reading needs no GL; acquisition (skypoint.db.acquire) and the light engine
are imported only when preprocess runs.
"""
from skypoint.db.pipeline import PreprocessReport, preprocess
from skypoint.db.store import PointDatabase, open_database

__all__ = ["PointDatabase", "PreprocessReport", "open_database", "preprocess"]
