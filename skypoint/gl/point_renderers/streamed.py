"""A point renderer that streams (skypoint.points.stream): one of the three
methods made on a PointPool the size of the memory budget, fed before each
frame by a ChunkStreamer with the chunks that frame draws. Drawn frames
equal the whole-database renderer's (the same pages in the same order, each
with at least the prefix the LOD draws); in free flight a chunk still on
its way is drawn coarser or not at all for a frame or two, never waited for.
"""
from __future__ import annotations

import time

import numpy as np

from skypoint import defaults
from skypoint.camera.view import View
from skypoint.gl.point_renderers.base import Frame, PointRenderer
from skypoint.points.pool import PointPool
from skypoint.points.stream import BudgetError, ChunkStreamer, format_bytes


class StreamedRenderer:
    """draw, render and render_srgb as PointRenderer's, for path frame
    at_frame(k) (None: free flight). wait: whether a path frame waits for
    the chunks it draws (export and the benchmark: yes; play after its
    first frame: no). Other attributes are the inner renderer's."""

    def __init__(self, renderer: PointRenderer, streamer: ChunkStreamer):
        self.renderer, self.streamer = renderer, streamer
        self.wait = True
        self.frame: int | None = None
        self.first_frame_s: float | None = None
        self._t0 = time.perf_counter()

    def __getattr__(self, name: str):
        return getattr(self.__dict__["renderer"], name)

    @property
    def max_splat_px(self) -> int:
        return self.renderer.max_splat_px

    @max_splat_px.setter
    def max_splat_px(self, value: int) -> None:
        self.renderer.max_splat_px = value

    def at_frame(self, k: int | None) -> None:
        self.frame = None if k is None else int(k)

    def _ready(self, view: View) -> None:
        self.streamer.update(view, self.frame, self.wait or self.first_frame_s is None)

    def _done(self) -> None:
        if self.first_frame_s is None:
            self.first_frame_s = time.perf_counter() - self._t0

    def draw(self, view: View, exposure: float, display: bool = True, framebuffer=None) -> None:
        self._ready(view)
        self.renderer.draw(view, exposure, display, framebuffer)
        self._done()

    def render(self, view: View, exposure: float) -> Frame:
        self._ready(view)
        out = self.renderer.render(view, exposure)
        self._done()
        return out

    def render_srgb(self, view: View, exposure: float) -> np.ndarray:
        self._ready(view)
        out = self.renderer.render_srgb(view, exposure)
        self._done()
        return out

    def release(self) -> None:
        self.streamer.close()
        self.renderer.release()


def make_streamed_renderer(ctx, db_path, path, resolution: tuple[int, int], sky_table: np.ndarray,
                           method: str, memory_bytes: int, colours, colouring: str | None = None,
                           max_splat_px: int = defaults.POINTS.max_splat_px,
                           n_points: int | None = None) -> StreamedRenderer:
    """The renderer of `method` (make_point_renderer's names) on a pool of
    memory_bytes // its bytes_per_point slots, streaming db_path's chunks
    coloured by `colours` (points.colours.ChunkColours), at most n_points
    (the database's) plus a page. BudgetError when the budget holds less
    than one chunk page."""
    from skypoint.db import open_database
    from skypoint.gl.point_renderers import METHODS, resolve_method
    from skypoint.points.cloud import CHUNK_POINTS

    cls = METHODS[resolve_method(ctx, method)]
    capacity = int(memory_bytes) // cls.bytes_per_point
    if n_points is not None:  # never more room than the whole database takes
        capacity = min(capacity, int(n_points) + CHUNK_POINTS)
    if capacity < CHUNK_POINTS:
        raise BudgetError(f"{format_bytes(memory_bytes)} is too small to hold any points; give --memory "
                          f"{format_bytes(64 * 1024**2)} or more", "--memory")
    t0 = time.perf_counter()
    renderer = cls(ctx, PointPool(capacity, True, max_splat_px), resolution, sky_table)
    lod = None if cls.method == "points" else renderer.lod
    try:
        streamer = ChunkStreamer(lambda: open_database(db_path, mode="r"), path, capacity, colours, colouring, lod=lod, budget_bytes=memory_bytes,
                                 bytes_per_point=cls.bytes_per_point)
    except BaseException:
        renderer.release()
        raise
    streamer.sink = renderer
    streamer.start()
    out = StreamedRenderer(renderer, streamer)
    out._t0 = t0
    return out
