"""The point database (paper §4): the on-disk store (store, schema, codec).

    from skypoint.db import open_database
    from skypoint.preprocess import preprocess     # acquisition, nearest distance, colouring
    with open_database("city.db") as db:          # "r": read-only, works while preprocess writes
        for chunk in db.iter_chunks(["position", "rgb"]):
            ...

Reading needs no GL; the stages that write a database are skypoint.preprocess.
"""
from skypoint.db.store import PointDatabase, open_database

__all__ = ["PointDatabase", "open_database"]
