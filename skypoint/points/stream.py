"""Streaming playback (no GL here): keep resident only the chunks the
current and coming frames need, within a memory budget.

A database chunk is one frame's new points; prepared (chunk_prep) it is
pages of CHUNK_POINTS, the renderer's culling chunks. For each view the
frustum and the renderer's point LOD (points.view.lod_chunks, the same call
the renderer makes) say which pages it draws and how long a prefix of each;
a chunk not read yet is needed when its box (the R*Tree's rows) is in view.
A background thread with its own read-only connection reads and prepares
chunks, nearest need first: on the path the frames ahead, in free flight
the chunks around the eye (an R*Tree query). The main thread uploads them
into the renderer's pool (a sink: write_points, set_chunks), evicting the
chunks least recently needed when the pool is full; what a frame itself
needs is never evicted, and a budget too small for it is a BudgetError
naming the smallest that works. See docs/scale.md.
"""
from __future__ import annotations

import bisect
import heapq
import itertools
import queue
import threading
from dataclasses import dataclass, field

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.camera.view import View
from skypoint.errors import InputError
from skypoint.geometry.frustum import cull_boxes
from skypoint.points.chunk_prep import PreparedChunk, page_counts, prepare_chunk
from skypoint.points.pack import BLOCK_POINTS
from skypoint.points.view import lod_chunks

#: Bounds of a page not read yet: far outside every frustum.
_FAR = np.float32(3e37)
#: Prepared chunks waiting for the main thread (each a chunk's packed points).
READY_QUEUE = 4


class BudgetError(InputError):
    """The memory budget cannot hold what one frame needs."""


def parse_memory(text: str | None) -> int:
    """Bytes of a --memory value: a number with an optional unit (B, KB, MB,
    GB, TB: powers of 1024; KiB, MiB, GiB too); None: the default
    (defaults.STREAM.memory_bytes). InputError for anything else."""
    if text is None:
        return int(defaults.STREAM.memory_bytes)
    units = {"": 1, "B": 1, "K": 1024, "KB": 1024, "KIB": 1024, "M": 1024**2, "MB": 1024**2, "MIB": 1024**2,
             "G": 1024**3, "GB": 1024**3, "GIB": 1024**3, "T": 1024**4, "TB": 1024**4, "TIB": 1024**4}
    s = str(text).strip().upper().replace(" ", "")
    i = len(s)
    while i and not (s[i - 1].isdigit() or s[i - 1] == "."):
        i -= 1
    try:
        value = float(s[:i])
    except ValueError:
        value = float("nan")
    unit = s[i:]
    if unit not in units or not np.isfinite(value) or value <= 0:
        raise InputError(f"must be a size such as 1.5GB or 800MB, got '{text}'", "--memory")
    return int(value * units[unit])


def format_bytes(n: float) -> str:
    """A byte count as --memory takes it (MB below a GB, else GB)."""
    return f"{n / 1024**3:.2f}GB" if n >= 1024**3 else f"{max(n / 1024**2, 1):.0f}MB"


class SlotAllocator:
    """First-fit ranges of a pool's slots, freed ranges merged with their neighbours."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self._free: list[tuple[int, int]] = [(0, self.capacity)] if capacity > 0 else []  # (start, length) sorted
        self.used = 0

    def alloc(self, n: int) -> int | None:
        """The first slot of n free consecutive slots, or None."""
        for i, (start, length) in enumerate(self._free):
            if length >= n:
                if length == n:
                    del self._free[i]
                else:
                    self._free[i] = (start + n, length - n)
                self.used += n
                return start
        return None

    def free(self, start: int, n: int) -> None:
        if n <= 0:
            return
        i = bisect.bisect(self._free, (start, n))
        self._free.insert(i, (start, n))
        # merge with the next, then the previous
        if i + 1 < len(self._free) and start + n == self._free[i + 1][0]:
            self._free[i] = (start, n + self._free[i + 1][1])
            del self._free[i + 1]
        if i > 0 and self._free[i - 1][0] + self._free[i - 1][1] == start:
            self._free[i - 1] = (self._free[i - 1][0], self._free[i - 1][1] + self._free[i][1])
            del self._free[i]
        self.used -= n

    def reset(self, used: int) -> None:
        """Slots 0 .. used taken, the rest one free range (after compacting)."""
        self.used = int(used)
        self._free = [(self.used, self.capacity - self.used)] if self.capacity > self.used else []


@dataclass
class _Resident:
    first: int
    size: int
    version: int
    last_used: int


@dataclass
class StreamStats:
    """What the streamer did: chunks read and uploaded, evicted, frames that
    waited for a chunk and how long (s), the most slots resident at once."""

    read: int = 0
    uploaded: int = 0
    evicted: int = 0
    waits: int = 0
    wait_seconds: float = 0.0
    peak_slots: int = 0
    peak_frame_slots: int = 0
    compactions: int = 0
    extra: dict = field(default_factory=dict)


class ChunkStreamer:
    """Resident chunks of one database for one renderer.

    open_db: opens the database read-only (called once here and once in
    the prefetch thread, each its own connection); path: its CameraPath (db.camera_path()); capacity:
    the pool's slots (budget // bytes_per_point); colours: a
    points.colours.ChunkColours; colouring: whose coloured chunks are played;
    lod, least: the renderer's point LOD (None: every point of each visible
    page, as the "points" method draws). budget_bytes, bytes_per_point: for
    messages. start() the prefetch thread; update() before each frame;
    close() at the end."""

    def __init__(self, open_db, path: CameraPath, capacity: int, colours, colouring: str | None = None,
                 lod: float | None = None, least: int = BLOCK_POINTS, budget_bytes: int | None = None,
                 bytes_per_point: int = 1, lookahead: int = defaults.STREAM.lookahead_frames,
                 free_radius: float = defaults.STREAM.free_radius_m):
        self.open_db, self.path, self.colours = open_db, path, colours
        self.lod, self.least = lod, int(least)
        self.lookahead, self.free_radius = int(lookahead), float(free_radius)
        self.bytes_per_point = int(bytes_per_point)
        self.budget_bytes = int(budget_bytes if budget_bytes is not None else capacity * bytes_per_point)
        self.db = open_db()
        self.being_written = self.db.being_written
        index = self.db.chunk_index(self.db.colouring_id(colouring))
        self.chunk_ids = index[:, 0].astype(np.int64)
        self.frames = index[:, 1].astype(np.int64)
        self.counts = index[:, 2].astype(np.int64)
        self._n_points = int(self.counts.sum())
        self.row_bounds = np.ascontiguousarray(index[:, 3:].reshape(-1, 2, 3), np.float64)
        self.eyes = path.eyes.astype(np.float32)
        # the pages of every chunk, known once it has been read once
        per_row = [page_counts(n) for n in self.counts]
        self.row_pages = np.cumsum([0] + [len(p) for p in per_row]).astype(np.int64)
        self.page_counts = np.concatenate(per_row + [np.zeros(0, np.int64)]).astype(np.int64)
        n_pages = len(self.page_counts)
        self.page_row = np.repeat(np.arange(len(self.counts)), np.diff(self.row_pages)).astype(np.int64)
        self.page_bounds = np.full((n_pages, 2, 3), _FAR, np.float32)
        self.page_area = np.zeros(n_pages)
        self.page_axis = np.zeros((n_pages, 3))
        self.known = np.zeros(len(self.counts), bool)
        # residency: each page's prefix in the pool and its first slot
        self.res_prefix = np.zeros(n_pages, np.int64)
        self.res_start = np.zeros(n_pages, np.int64)
        self.resident: dict[int, _Resident] = {}
        self.alloc = SlotAllocator(capacity)
        self.ready: dict[int, PreparedChunk] = {}
        self.sink = None
        self.stats = StreamStats()
        self._dirty = True
        self._tight = False  # once a frame did not fit: LOD prefixes only
        self._stale: set[int] = set()  # resident rows coloured under an earlier light
        self._colour_version = colours.version
        self._tick = 0
        self._need_cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._views: dict[int, View] = {}
        # the prefetch thread: requests (priority, seq, row), results
        self._requests: list[tuple[int, int, int]] = []
        self._pending: dict[int, int] = {}  # row -> its best priority asked for
        self._inflight: set[int] = set()  # rows being prepared, till _accept
        self._cv = threading.Condition()
        self._results: queue.Queue = queue.Queue(maxsize=READY_QUEUE)
        self._seq = itertools.count()
        self._retry_at: dict[int, int] = {}
        self._stop = False
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    # --- the prefetch thread -------------------------------------------------
    @property
    def n_points(self) -> int:
        return self._n_points

    def start(self) -> None:
        self._thread = threading.Thread(target=self._work, name="skypoint-prefetch", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        try:
            db = self.open_db()
        except BaseException as exc:
            self._error = exc
            self._results.put(None)
            return
        try:
            while True:
                with self._cv:
                    while not self._requests and not self._stop:
                        self._cv.wait()
                    if self._stop:
                        return
                    prio, _, row = heapq.heappop(self._requests)
                    if self._pending.get(row) != prio:
                        continue  # asked for again sooner, or already done
                    del self._pending[row]
                    self._inflight.add(row)
                prep = prepare_chunk(db, row, int(self.chunk_ids[row]), int(self.counts[row]),
                                     self.eyes[self.frames[row]], self.colours)
                while not self._stop:
                    try:
                        self._results.put(prep, timeout=0.1)
                        break
                    except queue.Full:
                        continue
        except BaseException as exc:  # re-raised in the main thread
            self._error = exc
            self._results.put(None)
        finally:
            db.close()

    def _request(self, row: int, prio: int) -> None:
        with self._cv:
            have = self._pending.get(row)
            if (have is not None and have <= prio) or row in self._inflight:
                return
            self._pending[row] = prio
            heapq.heappush(self._requests, (prio, next(self._seq), row))
            self._cv.notify()

    def close(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=10)
        self.db.close()

    # --- what a view needs ---------------------------------------------------
    def _view(self, k: int) -> View:
        if k not in self._views:
            self._views[k] = View.from_path(self.path, k)
            if len(self._views) > 4 * self.lookahead + 8:
                self._views.pop(next(iter(self._views)))
        return self._views[k]

    def need(self, view: View, frame: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pages (m,), prefix drawn of each (m,), rows not read yet whose box
        is in view) of a view: the renderer's own LOD selection over the pages
        read so far. Path frames are cached, and extended as rows are read."""
        if frame is not None and frame in self._need_cache:
            return self._need_cache[frame]
        pages, drawn = lod_chunks(self.page_bounds, self.page_counts, self.page_area, self.page_axis, view,
                                  self.lod, self.least)
        unknown = np.nonzero(~self.known)[0]
        if len(unknown):
            unknown = unknown[cull_boxes(self.row_bounds[unknown], view.view_projection())[0]]
        out = (pages, drawn.astype(np.int64), unknown)
        if frame is not None:
            self._need_cache[frame] = out
            if len(self._need_cache) > 4 * self.lookahead + 8:
                self._need_cache.pop(next(iter(self._need_cache)))
        return out

    def _extend_needs(self, row: int) -> None:
        """Row `row` was just read: the cached frames that saw its box see
        its pages now (lod_chunks over those pages alone: the rule is per page)."""
        a, b = self.row_pages[row], self.row_pages[row + 1]
        for k, (pages, drawn, unknown) in list(self._need_cache.items()):
            if row not in unknown:
                continue
            vis, dr = lod_chunks(self.page_bounds[a:b], self.page_counts[a:b], self.page_area[a:b],
                                 self.page_axis[a:b], self._view(k), self.lod, self.least)
            self._need_cache[k] = (np.concatenate([pages, a + vis]), np.concatenate([drawn, dr.astype(np.int64)]),
                                   unknown[unknown != row])

    def _near_rows(self, eye: np.ndarray) -> np.ndarray:
        """Rows whose box comes within free_radius of the eye (the R*Tree)."""
        r = self.free_radius
        ids = self.db.chunks_in_box(np.asarray(eye) - r, np.asarray(eye) + r)
        rows = np.searchsorted(self.chunk_ids, ids)
        ok = (rows < len(self.chunk_ids)) & (self.chunk_ids[np.minimum(rows, len(self.chunk_ids) - 1)] == ids)
        return rows[ok]

    # --- residency -------------------------------------------------------------
    def _satisfied(self, pages: np.ndarray, drawn: np.ndarray) -> np.ndarray:
        """Rows of the pages whose resident prefix is shorter than drawn, or
        whose colours are out of date."""
        short = self.page_row[pages[drawn > self.res_prefix[pages]]]
        if not self._stale:
            return np.unique(short)
        rows = np.unique(self.page_row[pages])
        stale = rows[np.isin(rows, np.fromiter(self._stale, np.int64))]
        return np.unique(np.concatenate([short, stale]))

    def _accept(self, prep: PreparedChunk) -> None:
        """A prepared chunk from the thread: its pages become known."""
        self.stats.read += 1
        row = prep.row
        with self._cv:
            self._inflight.discard(row)
        a, b = self.row_pages[row], self.row_pages[row + 1]
        if not self.known[row]:
            self.page_bounds[a:b], self.page_area[a:b], self.page_axis[a:b] = prep.bounds, prep.area, prep.axis_area
            self.known[row] = True
            self._extend_needs(row)
        if prep.version == self.colours.version:
            self.ready[row] = prep

    def _want(self, row: int, want: np.ndarray) -> np.ndarray:
        """The prefix to keep of each page of `row`: the most any view in
        the window draws, rounded up to a power of two (>= least); every
        point while the pool is less than half full or holds the whole
        database (no reading it again for a nearer view)."""
        a, b = self.row_pages[row], self.row_pages[row + 1]
        if not self._tight and (self.alloc.capacity >= self.n_points
                                or self.alloc.used + int(self.counts[row]) <= self.alloc.capacity // 2):
            return self.page_counts[a:b].copy()
        w = want[a:b]
        keep = np.where(w > 0, np.maximum(w, defaults.STREAM.min_prefix_points), 0)
        keep = np.where(keep > 0, 2 ** np.ceil(np.log2(np.maximum(keep, 1))).astype(np.int64), 0)
        return np.minimum(keep, self.page_counts[a:b])

    def _evict(self, row: int) -> None:
        rec = self.resident.pop(row)
        self._stale.discard(row)
        self.alloc.free(rec.first, rec.size)
        a, b = self.row_pages[row], self.row_pages[row + 1]
        self.res_prefix[a:b] = 0
        self.stats.evicted += 1
        self._dirty = True

    def _upload(self, row: int, keep: np.ndarray, protect: set[int], want: np.ndarray, now: bool) -> bool:
        """Put ready[row]'s prefixes `keep` into the pool, evicting rows not in
        `protect` (the current frame's) least recently used first, and for a
        row the frame draws (`now`) those the window wants too, last. False
        when it does not fit."""
        prep = self.ready[row]
        size = int(keep.sum())
        if row in self.resident:
            self._evict(row)
            self.stats.evicted -= 1  # replaced, not evicted
        first = self.alloc.alloc(size)
        if first is None:
            wanted = set(np.unique(self.page_row[np.nonzero(want)[0]]).tolist())
            order = sorted((r for r in self.resident if r not in protect and (now or r not in wanted)),
                           key=lambda r: (r in wanted, self.resident[r].last_used))
            for r in order:
                self._evict(r)
                first = self.alloc.alloc(size)
                if first is not None:
                    break
        if first is None and self.alloc.capacity - self.alloc.used >= size:
            self._compact()
            first = self.alloc.alloc(size)
        if first is None:
            return False
        a, b = self.row_pages[row], self.row_pages[row + 1]
        src = np.concatenate([[0], np.cumsum(self.page_counts[a:b])[:-1]])
        idx = np.concatenate([np.arange(s, s + k) for s, k in zip(src, keep)] + [np.zeros(0, np.int64)])
        self.sink.write_points(first, prep.pts[idx], prep.surf[idx], prep.lux[idx])
        self.res_prefix[a:b] = keep
        self.res_start[a:b] = first + np.concatenate([[0], np.cumsum(keep)[:-1]])
        self.resident[row] = _Resident(first, size, prep.version, self._tick)
        self._stale.discard(row)
        del self.ready[row]
        self.stats.uploaded += 1
        self.stats.peak_slots = max(self.stats.peak_slots, self.alloc.used)
        self._dirty = True
        return True

    def _compact(self) -> None:
        """Slide every resident chunk down to the pool's start, in order (the
        free room becomes one range): the sink moves their slots."""
        dst = 0
        for row, rec in sorted(self.resident.items(), key=lambda item: item[1].first):
            if rec.first != dst:
                self.sink.move_points(rec.first, dst, rec.size)
                a, b = self.row_pages[row], self.row_pages[row + 1]
                self.res_start[a:b] -= rec.first - dst
                rec.first = dst
            dst += rec.size
        self.alloc.reset(dst)
        self.stats.compactions += 1
        self._dirty = True

    def frame_need(self, view: View, frame: int | None = None) -> int:
        """Slots a view's chunks take at their LOD prefixes (rounded as kept):
        the least a pool must hold to draw it. Reads the rows in view not
        read yet (here, in this thread) to know their pages."""
        pages, drawn, unknown = self.need(view, frame)
        for r in unknown.tolist():
            if not self.known[r]:
                self._accept(prepare_chunk(self.db, r, int(self.chunk_ids[r]), int(self.counts[r]),
                                           self.eyes[self.frames[r]], self.colours))
        pages, drawn, _ = self.need(view, frame) if frame is not None else self.need(view)
        want = self._scatter(pages, drawn)
        tight, self._tight = self._tight, True
        need = sum(int(self._want(r, want).sum()) for r in np.unique(self.page_row[pages]).tolist())
        self._tight = tight
        return need

    def _too_small(self, view: View, frame: int | None) -> BudgetError:
        need = self.frame_need(view, frame)
        where = f"frame {frame}" if frame is not None else "this view"
        smallest = -(-need * self.bytes_per_point // 1024**2) * 1024**2 + 1024**2
        return BudgetError(f"{format_bytes(self.budget_bytes)} holds {self.alloc.capacity:,} points for this "
                           f"renderer; {where} needs {need:,}; the smallest that works: --memory "
                           f"{smallest // 1024**2}MB", "--memory")

    def _scatter(self, pages: np.ndarray, drawn: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.zeros(len(self.page_counts), np.int64) if out is None else out
        out[pages] = np.maximum(out[pages], drawn)  # a need's pages are distinct
        return out

    def update(self, view: View, frame: int | None = None, wait: bool = True) -> None:
        """Make the pool hold what `view` draws (path frame `frame`, or None
        in free flight), waiting for it when `wait`; ask the thread for the
        window ahead (the next lookahead frames, or the chunks around the
        eye); then tell the sink which chunks to draw."""
        import time

        if self._error is not None:
            raise self._error
        self._tick += 1
        if self.colours.version != self._colour_version:  # the light changed: colour every resident chunk again
            self._colour_version = self.colours.version
            self._stale = set(self.resident)
            self.ready.clear()
        self._drain(block=False)
        t0 = None
        ahead, want_ahead = self._ahead(view, frame)
        while True:
            pages, drawn, unknown = self.need(view, frame)
            want = self._scatter(pages, drawn, want_ahead.copy())
            protect = set(np.unique(self.page_row[pages]).tolist())
            for r in protect:
                if r in self.resident:
                    self.resident[r].last_used = self._tick
            missing = np.concatenate([self._satisfied(pages, drawn), unknown]).tolist()
            want_now = self._scatter(pages, drawn)
            for r in missing:  # what the thread has ready for this frame goes in now
                if not (r in self.ready and self.known[r]):
                    continue
                # once tight, this frame's own prefixes only (the window's come later if there is room)
                if self._upload(r, self._want(r, want_now if self._tight else want), protect, want, True):
                    continue
                if not self._tighten(want_now):
                    raise self._too_small(view, frame)
            still = self._satisfied(pages, drawn).tolist() + [r for r in unknown.tolist() if not self.known[r]]
            for r in still:
                self._request(int(r), 0)
            if not still or not wait:
                break
            if t0 is None:
                t0 = time.perf_counter()
                self.stats.waits += 1
            if not self._help():
                self._drain(block=True)
        if t0 is not None:
            self.stats.wait_seconds += time.perf_counter() - t0
            ahead, want_ahead = self._ahead(view, frame)
            want = self._scatter(pages, drawn, want_ahead.copy())
        for r in list(self.ready):  # the rest of what is ready: for the frames ahead
            if r in self.resident and self.resident[r].version == self.colours.version:
                del self.ready[r]  # already there
                continue
            keep = self._want(r, want) if self.known[r] else None
            if keep is None or not keep.any():
                del self.ready[r]  # not wanted any more
            elif not self._upload(r, keep, protect, want, False):
                del self.ready[r]  # no room now: read again later
                self._retry_at[r] = self._tick + 8
        self._request_ahead(ahead)
        self.stats.peak_frame_slots = max(self.stats.peak_frame_slots, int(self.res_prefix[pages].sum()))
        self._publish()

    def _ahead(self, view: View, frame: int | None) -> tuple[list, np.ndarray]:
        """The window's needs [(distance, pages, drawn, rows not read)] and
        the most each page is drawn in it: the next lookahead path frames,
        or in free flight every page of the chunks around the eye (a least
        prefix, so turning finds them)."""
        want = np.zeros(len(self.page_counts), np.int64)
        ahead: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        if frame is not None:
            for d in range(1, self.lookahead + 1):
                k = frame + d
                if k >= self.path.n_frames:
                    break
                ahead.append((d, *self.need(self._view(k), k)))
                self._scatter(ahead[-1][1], ahead[-1][2], want)
        else:
            near = self._near_rows(view.eye)
            near_pages = np.concatenate([np.arange(self.row_pages[r], self.row_pages[r + 1]) for r in near]
                                        + [np.zeros(0, np.int64)]).astype(np.int64)
            near_known = near_pages[self.known[self.page_row[near_pages]]]
            ahead.append((1, near_known, np.full(len(near_known), self.least, np.int64), near[~self.known[near]]))
            self._scatter(near_known, ahead[-1][2], want)
        return ahead, want

    def _tighten(self, want_now: np.ndarray) -> bool:
        """A frame does not fit: from now on keep only the LOD's prefixes,
        and let go of the chunks held beyond this frame's (read again).
        False when none was."""
        self._tight = True
        over = [r for r in self.resident if self.resident[r].size > int(self._want(r, want_now).sum())]
        for r in over:
            self._evict(r)
        return bool(over)

    def _help(self) -> bool:
        """While a frame waits: prepare the most urgent request here too
        (the main thread's connection), beside the thread. False when none
        is left to take."""
        with self._cv:
            while self._requests:
                prio, _, row = heapq.heappop(self._requests)
                if self._pending.get(row) == prio:
                    del self._pending[row]
                    self._inflight.add(row)
                    break
            else:
                return False
        self._accept(prepare_chunk(self.db, row, int(self.chunk_ids[row]), int(self.counts[row]),
                                   self.eyes[self.frames[row]], self.colours))
        self._drain(block=False)
        return True

    def _request_ahead(self, ahead: list) -> None:
        """Ask for the window's rows that are short of what a view ahead
        draws (or not read yet), each at the distance of the first such view."""
        first: dict[int, int] = {}
        for d, p, dr, unk in reversed(ahead):
            for r in np.concatenate([self._satisfied(p, dr), unk]).tolist():
                first[r] = d
        for r, d in first.items():
            if self._retry_at.get(r, 0) <= self._tick and r not in self.ready and r not in self._inflight:
                self._request(int(r), d)

    def _drain(self, block: bool) -> None:
        """Take what the thread has finished (at least one when `block`)."""
        while True:
            try:
                prep = self._results.get(timeout=300.0) if block else self._results.get_nowait()
            except queue.Empty:
                if block:
                    raise RuntimeError("the chunk prefetch thread stopped answering") from None
                return
            if prep is None:
                raise self._error or RuntimeError("the chunk prefetch thread stopped")
            self._accept(prep)
            block = False

    def _publish(self) -> None:
        if not self._dirty:
            return
        act = np.nonzero(self.res_prefix)[0]
        start = np.append(self.res_start[act], 0)
        self.sink.set_chunks(start, self.page_counts[act], self.res_prefix[act], self.page_bounds[act],
                             self.page_area[act], self.page_axis[act])
        self._dirty = False

    @property
    def resident_points(self) -> int:
        """Slots the resident chunks take (allocated; bytes: x bytes_per_point)."""
        return int(self.alloc.used)

    @property
    def resident_bytes(self) -> int:
        """Bytes the resident points take in the renderer (slots x bytes_per_point)."""
        return self.resident_points * self.bytes_per_point

    def preview_rgb(self, n_chunks: int = 4) -> np.ndarray:
        """(m, 3) linear colours of a few chunks (the first frames'), for an
        exposure when the database has no sky."""
        parts = [self.colours.colours(self.db, int(self.chunk_ids[r]), int(self.counts[r]))[0]
                 for r in range(min(n_chunks, len(self.counts)))]
        return np.concatenate(parts + [np.zeros((0, 3), np.float32)])
