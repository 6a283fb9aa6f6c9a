"""Streamed frames against the whole-database renderer's along the path
(skypoint.gl.point_renderers.streamed): under a budget that makes chunks
come and go, every frame has the same pixels as the renderer given every
chunk (points.cloud.cloud_from_database, made chunk by chunk as the streamer makes them)."""
from __future__ import annotations

import numpy as np
import pytest

from helpers.stream import make_stream_db
from skypoint.camera.view import View
from tolerances import STREAM_SAME_PIXELS

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return make_stream_db(tmp_path_factory.mktemp("stream_gl"))


def _most_needed(db, path, method: str) -> int:
    """The most slots a frame of the path takes with this method's LOD."""
    from skypoint import defaults
    from skypoint.db import open_database
    from skypoint.points.colours import StoredColours
    from skypoint.points.stream import ChunkStreamer

    lod = None if method == "points" else defaults.POINTS.lod_points_per_pixel
    s = ChunkStreamer(lambda: open_database(db), path, 10**8, StoredColours(), lod=lod)
    try:
        return max(s.frame_need(View.from_path(path, k), k) for k in range(path.n_frames))
    finally:
        s.close()


@pytest.mark.parametrize("method,step", [("cpu", 1), ("compute", 5), ("points", 5)])
def test_streamed_frames_equal_the_whole_database_renderer(gl_ctx, db, method, step):
    from skypoint.db import open_database
    from skypoint.gl.point_renderers import METHODS, make_point_renderer
    from skypoint.points.cloud import cloud_from_database
    from skypoint.points.sky import sky_map
    from skypoint.render.export import make_source_renderer, open_source, path_exposure

    probe = open_source(db, None, 1)
    memory = int(_most_needed(db, probe.path, method) * 1.2) * METHODS[method].bytes_per_point
    src = open_source(db, None, memory)
    # with the LOD the whole database does not fit (the "points" method draws every point in view)
    evicts = method != "points"
    assert memory < src.n_points * METHODS[method].bytes_per_point or not evicts
    table, k_exp = sky_map(src.sky), path_exposure(src.sky, None)
    streamed = make_source_renderer(gl_ctx, src, table, method)
    with open_database(db) as d:
        whole = make_point_renderer(gl_ctx, cloud_from_database(d), src.path.resolution, table, method)
    try:
        same = []
        for k in range(0, src.path.n_frames, step):
            view = View.from_path(src.path, k)
            streamed.at_frame(k)
            a = streamed.render_srgb(view, k_exp).copy()
            same.append(float(np.mean(np.all(a == whole.render_srgb(view, k_exp), axis=2))))
        k = src.path.n_frames // 2  # a linear frame (export's EXR) too
        streamed.at_frame(k)
        lin_a = streamed.render(View.from_path(src.path, k), k_exp)
        lin_b = whole.render(View.from_path(src.path, k), k_exp)
        stats = streamed.streamer.stats
        assert streamed.streamer.resident_bytes <= memory
    finally:
        streamed.release()
        whole.release()
    assert min(same) >= STREAM_SAME_PIXELS, f"worst frame: {min(same):.5f} of the pixels the same"
    assert np.mean(np.all(lin_a.linear == lin_b.linear, axis=2)) >= STREAM_SAME_PIXELS
    assert stats.evicted > 0 or not evicts  # the budget made chunks come and go


def test_free_flight_never_waits(gl_ctx, db):
    """Off the path a frame draws what is resident and asks for the rest."""
    from skypoint.render.export import make_source_renderer, open_source, path_exposure
    from skypoint.points.sky import sky_map

    src = open_source(db, None, 256 * 1024**2)
    r = make_source_renderer(gl_ctx, src, sky_map(src.sky), "cpu")
    try:
        r.at_frame(0)
        r.render_srgb(View.from_path(src.path, 0), path_exposure(src.sky, None))
        waits = r.streamer.stats.waits
        r.at_frame(None)
        v = View.from_path(src.path, src.path.n_frames - 1)
        for _ in range(5):
            r.render_srgb(v, path_exposure(src.sky, None))
        assert r.streamer.stats.waits == waits
        assert r.points_drawn > 0
    finally:
        r.release()


class _Brighter:
    """The stored colours times (1 + version): a stand-in for a live relighter."""

    def __init__(self):
        from skypoint.points.colours import StoredColours

        self.stored, self.version = StoredColours(), 0

    def colours(self, db, chunk, n):
        rgb, lux = self.stored.colours(db, chunk, n)
        return rgb * (1.0 + self.version), lux

    def invalidate(self):
        self.version += 1


def test_invalidate_colours_every_resident_chunk_again(gl_ctx, db):
    import dataclasses

    from skypoint.db import open_database
    from skypoint.gl.point_renderers import make_point_renderer
    from skypoint.points.cloud import cloud_from_database
    from skypoint.points.sky import sky_map
    from skypoint.render.export import make_source_renderer, open_source, path_exposure

    src = open_source(db, None, 256 * 1024**2)
    table, k_exp = sky_map(src.sky), path_exposure(src.sky, None) / 2.0
    light = _Brighter()
    streamed = make_source_renderer(gl_ctx, src, table, "cpu", colours=light)
    with open_database(db) as d:
        cloud = cloud_from_database(d)
    whole = make_point_renderer(gl_ctx, dataclasses.replace(cloud, rgb=cloud.rgb * 2.0), src.path.resolution, table,
                                "cpu")
    try:
        for k in (0, 1):
            streamed.at_frame(k)
            before = streamed.render_srgb(View.from_path(src.path, k), k_exp).copy()
        light.invalidate()
        streamed.at_frame(2)
        view = View.from_path(src.path, 2)
        after = streamed.render_srgb(view, k_exp).copy()
        want = whole.render_srgb(view, k_exp)
    finally:
        streamed.release()
        whole.release()
    assert np.mean(np.all(after == want, axis=2)) >= STREAM_SAME_PIXELS
    assert before.mean() < after.mean()  # the new light is on every chunk drawn
