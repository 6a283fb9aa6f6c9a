"""The chunk streamer without GL (skypoint.points.stream): a recording sink
stands in for the renderer, so what is resident is counted in slots, not RSS."""
from __future__ import annotations

import numpy as np
import pytest

from helpers.stream import make_stream_db
from skypoint.camera.view import View
from skypoint.errors import InputError
from skypoint.points.colours import StoredColours
from skypoint.points.stream import ChunkStreamer, SlotAllocator, parse_memory


class Sink:
    """Counts the slots written and the resident prefixes the streamer publishes."""

    def __init__(self, capacity: int):
        self.slots = np.zeros(capacity, bool)
        self.published = 0

    def write_points(self, first, pts, surf, lux):
        self.slots[first:first + len(pts)] = True

    def move_points(self, src, dst, n):
        self.slots[dst:dst + n] = self.slots[src:src + n].copy()

    def set_chunks(self, start, counts, resident, bounds, area, axis):
        assert np.all(resident <= counts)
        self.published = int(resident.sum())


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return make_stream_db(tmp_path_factory.mktemp("stream_core"))


def _streamer(db, capacity):
    from skypoint.db import open_database

    with open_database(db) as d:
        path = d.camera_path()
    s = ChunkStreamer(lambda: open_database(db), path, capacity, StoredColours(), lod=1.0)
    s.sink = Sink(capacity)
    return s, path


def test_budget_keeps_resident_points_bounded_and_each_frame_complete(db):
    probe, path = _streamer(db, 10**8)
    most = max(probe.frame_need(View.from_path(path, k), k) for k in range(path.n_frames))
    total = probe.n_points
    probe.close()
    capacity = int(most * 1.2)
    assert capacity < total  # the budget cannot hold the database: chunks must come and go
    s, path = _streamer(db, capacity)
    s.start()
    try:
        for k in range(path.n_frames):
            view = View.from_path(path, k)
            s.update(view, k)
            assert s.resident_points <= capacity
            assert s.sink.published <= capacity
            pages, drawn, unknown = s.need(view, k)
            assert len(unknown) == 0 and np.all(s.res_prefix[pages] >= drawn)  # nothing the frame draws is missing
    finally:
        s.close()
    assert s.stats.evicted > 0 and s.stats.peak_slots <= capacity


def test_too_small_budget_names_the_smallest_that_works(db):
    s, path = _streamer(db, 20_000)
    s.start()
    try:
        with pytest.raises(InputError, match=r"the smallest that works: --memory \d+MB") as err:
            s.update(View.from_path(path, 0), 0)
    finally:
        s.close()
    assert "frame 0" in str(err.value)


def test_open_reads_no_points(db, monkeypatch):
    """A streamer opens on the chunk table and the R*Tree's rows alone."""
    from skypoint.db.store import PointDatabase

    def refuse(*args, **kwargs):
        raise AssertionError("a point column was read while opening")

    monkeypatch.setattr(PointDatabase, "read_chunk_columns", refuse)
    monkeypatch.setattr(PointDatabase, "_read_colours", refuse)
    s, _ = _streamer(db, 1000)
    assert s.n_points == 600_000 and len(s.chunk_ids) > 0
    s.close()


def test_memory_sizes():
    assert parse_memory("1.5GB") == int(1.5 * 1024**3)
    assert parse_memory("800mb") == 800 * 1024**2
    assert parse_memory(None) > 0
    for bad in ("lots", "-1GB", "0", "12XB"):
        with pytest.raises(InputError, match="--memory"):
            parse_memory(bad)


def test_slot_allocator_merges_freed_ranges():
    a = SlotAllocator(100)
    x, y, z = a.alloc(30), a.alloc(30), a.alloc(30)
    assert (x, y, z) == (0, 30, 60) and a.alloc(20) is None
    a.free(x, 30)
    a.free(y, 30)
    assert a.alloc(60) == 0 and a.used == 90
