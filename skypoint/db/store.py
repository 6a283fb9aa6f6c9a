"""PointDatabase: the on-disk point store (SQLite; WAL while written) and its reader API.

Readers (mode "r") open the file read-only and may do so while `preprocess`
writes: WAL gives each query a consistent snapshot, and a chunk never changes
once committed. The writer (mode "w") commits each frame's chunk together with
its frames row, so a crash leaves whole frames only. No GL here.
"""
from __future__ import annotations

import contextlib
import datetime as dt
import errno
import json
import math
import os
import sqlite3
import struct
import warnings
from pathlib import Path
from typing import Any, Iterator, Sequence
from urllib.parse import quote

import numpy as np

from skypoint.db import schema
from skypoint.db.codec import decode_column, decode_octahedral, encode_column
from skypoint.errors import DatabaseError, OutputError

SQLITE_MAGIC = b"SQLite format 3\x00"
#: The one-line refusal of a second writer (docs/reliability.md#one-writer).
WRITER_BUSY = "another skypoint preprocess is writing this database; wait for it to finish or stop it"
#: Seconds a lock another program holds on the file is waited for in silence,
#: then (with a warning line) up to LOCK_WAIT_S in all.
LOCK_NOTICE_S = 2.0
LOCK_WAIT_S = 30.0

try:
    import fcntl
except ImportError:  # not POSIX: no writer lock beyond SQLite's own
    fcntl = None


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def check_header(path: Path) -> str | None:
    """Refuse a file that is not SQLite; return why it looks truncated (shorter
    than page 1 says), else None. A short file is not judged here: a
    checkpoint interrupted (or still running) leaves the file short while the
    -wal holds the rest (docs/reliability.md#checkpoints)."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(100)
    except OSError as exc:
        raise DatabaseError(f"cannot read the database ({exc.strerror})", path) from None
    if len(head) < 100 or head[:16] != SQLITE_MAGIC:
        raise DatabaseError("not a skypoint database (not an SQLite file)", path)
    page_size = struct.unpack(">H", head[16:18])[0]
    page_size = 65536 if page_size == 1 else page_size
    pages = struct.unpack(">I", head[28:32])[0]
    if page_size * pages > size:
        return f"the database is truncated ({size} bytes, its header says {page_size * pages})"
    return None


def _has_wal(path: Path) -> bool:
    wal = Path(f"{path}-wal")
    return wal.is_file() and wal.stat().st_size > 0


def open_database(path: str | os.PathLike, mode: str = "r") -> "PointDatabase":
    """Open a point database: "r" read-only (works while a writer commits),
    "w" read-write, created empty if missing, and the one writer: DatabaseError
    (WRITER_BUSY) while another process has it open "w". DatabaseError naming
    the file for a missing, foreign, corrupt, truncated, read-only, locked or
    newer-schema file; OutputError if it cannot be created."""
    if mode not in ("r", "w"):
        raise ValueError(f"mode must be 'r' or 'w', got {mode!r}")
    p = Path(path)
    fd = None
    try:
        if not p.exists():
            if mode == "r":
                raise DatabaseError("no such database", p)
            fd = _create(p)
        elif not p.is_file():
            raise DatabaseError("not a skypoint database (not a file)", p)
        if fd is None:
            fd = _lock(p, mode)
        short = check_header(p)
        if short is not None and not _has_wal(p):
            short = check_header(p)     # a checkpoint may have just ended and removed the -wal
            if short is not None and not _has_wal(p):
                raise DatabaseError(short, p)
        try:
            if mode == "r":
                conn = sqlite3.connect(f"file:{quote(str(p.resolve()))}?mode=ro", uri=True, timeout=LOCK_NOTICE_S,
                                       isolation_level=None, check_same_thread=False)
            else:
                conn = sqlite3.connect(str(p), timeout=LOCK_NOTICE_S, isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:
            raise DatabaseError(f"cannot open the database ({exc})", p) from None
    except BaseException:
        if fd is not None:
            os.close(fd)
        raise
    db = PointDatabase(conn, p, mode, fd)
    try:
        db._open_checks(short)
    except BaseException:
        db.close(checkpoint=False)
        raise
    return db


def _lock(path: Path, mode: str) -> int | None:
    """A descriptor of the database file, for "w" holding an exclusive flock:
    the one-writer lock, which the OS drops when the process dies. flock and
    SQLite's fcntl locks do not interact on Linux; the descriptor is closed
    only after the connection (closing any descriptor of a file drops the
    process's fcntl locks on it, SQLite's included)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise DatabaseError(f"cannot read the database ({exc.strerror})", path) from None
    if mode == "w" and fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DatabaseError(WRITER_BUSY, path) from None
        except OSError:     # a filesystem without flock: SQLite's own locks only
            pass
    return fd


def _create(path: Path) -> int | None:
    """Write an empty database under a temporary name, take the writer lock on
    it and link it into place; None when another process created `path` first
    (open it as any existing database). Never replaces a file: two creators
    racing get one database. A failed creation leaves nothing behind."""
    if not path.parent.is_dir():
        raise OutputError("cannot create the database: its folder does not exist or is not a folder", path)
    tmp = path.with_name(f".{path.name}.creating-{os.getpid()}")
    fd = None
    try:
        tmp.unlink(missing_ok=True)     # left by a killed run of this pid: ours
        conn = sqlite3.connect(str(tmp), isolation_level=None)
        try:
            conn.execute(f"PRAGMA application_id = {schema.APPLICATION_ID}")
            conn.executescript("BEGIN;" + schema.DDL + "COMMIT;")
            conn.execute("INSERT INTO meta VALUES ('schema_version', ?), ('created', ?)",
                         (str(schema.SCHEMA_VERSION), _now()))
            conn.execute(f"PRAGMA user_version = {schema.SCHEMA_VERSION}")
        finally:
            conn.close()
        fd = _lock(tmp, "w")
        try:
            os.link(tmp, path)
        except FileExistsError:
            os.close(fd)
            return None
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
            os.close(fd)
            fd = _create_without_link(tmp, path)
        return fd
    except (sqlite3.Error, OSError) as exc:
        if fd is not None:
            os.close(fd)
        raise OutputError(f"cannot create the database ({exc})", path) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _create_without_link(tmp: Path, path: Path) -> int | None:
    """_create on a filesystem without hard links: O_EXCL-create `path`, lock
    it, copy the empty database in. None when another process created it."""
    try:
        out = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    except FileExistsError:
        return None
    try:
        fd = _lock(path, "w")
        os.write(out, tmp.read_bytes())
        os.fsync(out)
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    finally:
        os.close(out)
    return fd


class _Locked(Exception):
    """SQLite answered BUSY or LOCKED: another program holds a lock on the file."""


def _is_locked(exc: sqlite3.Error) -> bool:
    code = getattr(exc, "sqlite_errorcode", None)
    if code is not None:
        return code & 0xFF in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED)
    return "locked" in str(exc) or "busy" in str(exc)


def _is_readonly(exc: sqlite3.Error) -> bool:
    code = getattr(exc, "sqlite_errorcode", None)
    if code is not None:
        return code & 0xFF == sqlite3.SQLITE_READONLY
    return "readonly" in str(exc)


class PointDatabase:
    """A point database file; see the module docstring and schema.py."""

    def __init__(self, conn: sqlite3.Connection, path: Path, mode: str, lock_fd: int | None = None):
        self._conn = conn
        self.path = path
        self.mode = mode
        self._lock_fd = lock_fd

    # --- opening ---------------------------------------------------------
    def _open_checks(self, short: str | None) -> None:
        """_check, saying so when another program's lock makes it wait past
        LOCK_NOTICE_S; then, for a file shorter than its header (`short`), let
        SQLite judge with the -wal: quick_check."""
        try:
            self._check()
        except _Locked:
            warnings.warn(f"{self.path}: locked by another program; waiting up to {LOCK_WAIT_S:g} s for it")
            self._conn.execute(f"PRAGMA busy_timeout = {int((LOCK_WAIT_S - LOCK_NOTICE_S) * 1000)}")
            try:
                self._check()
            except _Locked as exc:
                raise DatabaseError(f"the database is locked by another program ({exc}); try again when it has "
                                    "finished", self.path) from None
        self._conn.execute(f"PRAGMA busy_timeout = {int(LOCK_WAIT_S * 1000)}")
        if short is not None and self.mode == "r":     # the writer's _check ran quick_check
            try:
                ok = self._one("PRAGMA quick_check")
            except sqlite3.Error as exc:
                ok = str(exc)
            if ok != "ok":
                raise DatabaseError(f"{short}, and its -wal does not complete it ({ok})", self.path)

    def _check(self) -> None:
        try:
            app = self._one("PRAGMA application_id")
            version = self._one("PRAGMA user_version")
            if app != schema.APPLICATION_ID:
                raise DatabaseError("not a skypoint database (an SQLite file of another program)", self.path)
            if version > schema.SCHEMA_VERSION:
                raise DatabaseError(f"made by a newer skypoint (schema version {version}, this one reads up to "
                                    f"{schema.SCHEMA_VERSION}); upgrade skypoint", self.path)
            if version < 1:
                raise DatabaseError(f"unknown schema version {version}", self.path)
            if self.mode == "w":
                self._conn.execute("PRAGMA journal_mode = WAL")
                # FULL: a committed frame survives power loss, not only a crash.
                self._conn.execute("PRAGMA synchronous = FULL")
                ok = self._one("PRAGMA quick_check")
                if ok != "ok":
                    raise DatabaseError(f"the database is corrupt ({ok})", self.path)
            self._meta = dict(self._conn.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.Error as exc:
            if _is_locked(exc):
                raise _Locked(str(exc)) from None
            if _is_readonly(exc) or (self.mode == "w" and not (os.access(self.path, os.W_OK)
                                                                and os.access(self.path.parent, os.W_OK))):
                raise DatabaseError(f"the database is read-only ({exc}); preprocess needs to write it and to create "
                                    f"{self.path.name}-wal beside it", self.path) from None
            raise DatabaseError(f"not a readable skypoint database ({exc})", self.path) from None

    @property
    def being_written(self) -> bool:
        """True while another process has this database open "w" (a preprocess)."""
        if self.mode == "w" or self._lock_fd is None or fcntl is None:
            return False
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        except OSError:
            return False
        fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
        return False

    def _one(self, sql: str, args: Sequence = ()) -> Any:
        row = self._conn.execute(sql, args).fetchone()
        return None if row is None else row[0]

    def _q(self, sql: str, args: Sequence = ()) -> list[tuple]:
        try:
            return self._conn.execute(sql, args).fetchall()
        except sqlite3.Error as exc:
            raise DatabaseError(f"the database is corrupt or unreadable ({exc})", self.path) from None

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic write: BEGIN IMMEDIATE ... COMMIT, rolled back on error."""
        if self.mode != "w":
            raise DatabaseError("opened read-only", self.path)
        try:
            self._conn.execute("BEGIN IMMEDIATE")
        except sqlite3.Error as exc:
            raise DatabaseError(f"cannot write the database ({exc})", self.path) from None
        try:
            yield self._conn
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("ROLLBACK")
            raise
        try:
            self._conn.execute("COMMIT")
        except sqlite3.Error as exc:
            raise DatabaseError(f"cannot write the database ({exc})", self.path) from None

    def close(self, checkpoint: bool = True) -> None:
        """Close; the writer first checkpoints the WAL into the file and leaves
        WAL mode, so the file stands alone: read-only openers of a WAL file
        cannot remove the -wal and -shm files they create, which would be left
        beside the database after every `skypoint info`, play or export.
        (Skipped while a reader still has the file open: it stays in WAL mode
        until the next writer closes.) Then the writer lock goes."""
        if self.mode == "w" and checkpoint:
            with contextlib.suppress(sqlite3.Error):
                self._conn.execute("PRAGMA busy_timeout = 0")
                self._conn.execute("PRAGMA journal_mode = DELETE")
        self._conn.close()
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "PointDatabase":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- meta ------------------------------------------------------------
    def meta(self, key: str, default: str | None = None) -> str | None:
        row = self._q("SELECT value FROM meta WHERE key = ?", (key,))
        return row[0][0] if row else default

    def initialise(self, scene_fingerprint: str, path_fingerprint: str, path_json: dict,
                   extra: dict[str, str] | None = None) -> bool:
        """Record the scene and path of a new database, or check an existing
        one was made from the same; True if it was new. DatabaseError, before
        any write, for another scene or path."""
        have_scene, have_path = self.meta("scene_fingerprint"), self.meta("path_fingerprint")
        if have_scene is not None:
            if have_scene != scene_fingerprint:
                raise DatabaseError(f"made from another scene (fingerprint {have_scene}, this scene "
                                    f"{scene_fingerprint}); use another --db or delete this one", self.path)
            if have_path != path_fingerprint:
                raise DatabaseError(f"made from another camera path (fingerprint {have_path}, this path "
                                    f"{path_fingerprint}); use another --db or delete this one", self.path)
            return False
        rows = {"scene_fingerprint": scene_fingerprint, "path_fingerprint": path_fingerprint,
                "path_json": json.dumps(path_json), **(extra or {})}
        with self.transaction() as c:
            c.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", list(rows.items()))
        return True

    @property
    def max_splat_px(self) -> int:
        """The largest reach (px) of a point's surfel: what the acquisition
        covered with, so what playback may draw (meta max_splat_px; databases
        made before it was recorded: DATABASE.legacy_max_splat_px)."""
        from skypoint import defaults

        value = self._meta_number("max_splat_px", defaults.DATABASE.legacy_max_splat_px)
        if value != int(value) or value < 1:
            raise DatabaseError(f"meta max_splat_px is {value:g}, not a whole number of pixels >= 1", self.path)
        return int(value)

    @property
    def surfel_max_elongation(self) -> float:
        """The cap on a surfel's long semi-axis over its short one that the
        acquisition covered with, so what playback draws (meta
        surfel_max_elongation; databases made before it was recorded:
        DATABASE.legacy_elongation, i.e. uncapped)."""
        from skypoint import defaults

        value = self._meta_number("surfel_max_elongation", defaults.DATABASE.legacy_elongation)
        if value < 1.0:
            raise DatabaseError(f"meta surfel_max_elongation is {value:g}, below 1 (a surfel's long axis over its "
                                "short one)", self.path)
        return value

    @property
    def origin(self) -> tuple[float, float, float]:
        """Float64 world coordinates of the local (0, 0, 0) its positions and
        camera path are relative to (meta origin, JSON [x, y, z]; databases
        made before it was recorded, or of a scene near the origin: zero)."""
        text = self.meta("origin")
        if text is None:
            return (0.0, 0.0, 0.0)
        try:
            value = json.loads(text)
            ok = (isinstance(value, list) and len(value) == 3
                  and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value))
        except ValueError:
            ok = False
        if not ok:
            raise DatabaseError(f"meta origin is {text!r}, not [x, y, z] in metres", self.path)
        return (float(value[0]), float(value[1]), float(value[2]))

    @property
    def crs(self) -> str | None:
        """The scene's CRS (meta crs; None where the scene files did not say)."""
        return self.meta("crs") or None

    def _meta_number(self, key: str, default: float) -> float:
        """A numeric meta value (default when missing); DatabaseError naming
        the file and the key when it is no finite number (a hand-edited or
        damaged database)."""
        text = self.meta(key)
        if text is None:
            return float(default)
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not math.isfinite(value):
            raise DatabaseError(f"meta {key} is {text!r}, not a number", self.path)
        return value

    @property
    def n_points(self) -> int:
        return int(self._q("SELECT COALESCE(SUM(n), 0) FROM chunks")[0][0])

    @property
    def frames_done(self) -> int:
        """Frames acquired, counted from frame 0 (frames commit in order)."""
        return int(self._q("SELECT COUNT(*) FROM frames")[0][0])

    @property
    def n_frames(self) -> int:
        text = self.meta("path_json")
        return 0 if text is None else len(json.loads(text)["cameras"])

    def camera_path(self):
        """The CameraPath the database was made for."""
        from skypoint.camera.path import path_from_dict

        text = self.meta("path_json")
        if text is None:
            raise DatabaseError("the database holds no camera path yet (preprocess never ran)", self.path)
        return path_from_dict(json.loads(text), self.path)

    def info(self) -> dict[str, Any]:
        """Summary for `skypoint info` (see the reader API in the package docstring)."""
        path = json.loads(self.meta("path_json") or "null")
        origin = self.origin
        b = self._q("SELECT MIN(min_x), MIN(min_y), MIN(min_z), MAX(max_x), MAX(max_y), MAX(max_z) FROM chunk_bounds")[0]
        size = sum(f.stat().st_size for f in (self.path, Path(str(self.path) + "-wal")) if f.exists())
        return {"path": str(self.path),
                "points": self.n_points,
                "frames": 0 if path is None else len(path["cameras"]),
                "frames_done": self.frames_done,
                "resolution": None if path is None else list(path["resolution"]),
                "schema_version": int(self._one("PRAGMA user_version")),
                "bounds": None if b[0] is None else [[lo + o for lo, o in zip(b[:3], origin)],
                                                     [hi + o for hi, o in zip(b[3:], origin)]],
                "origin": list(origin),
                "crs": self.crs,
                "colourings": self.colourings(),
                "scene_fingerprint": self.meta("scene_fingerprint"),
                "path_fingerprint": self.meta("path_fingerprint"),
                "scene_sources": json.loads(self.meta("scene_sources", "[]")),
                "max_splat_px": self.max_splat_px,
                "surfel_max_elongation": self.surfel_max_elongation,
                "created": self.meta("created"),
                "sky_visibility": self._sky_visibility(),
                "size_bytes": size}

    def _sky_visibility(self) -> dict[str, Any] | None:
        """meta sky_basis (the stored sky visibility's basis, JSON) with the
        points that have it, or None when `skypoint visibility` never ran."""
        text = self.meta("sky_basis")
        if text is None:
            return None
        try:
            basis = json.loads(text)
        except ValueError:
            raise DatabaseError(f"meta sky_basis is {text!r}, not JSON", self.path) from None
        column = basis.get("column", "sky_cells") if isinstance(basis, dict) else "sky_cells"
        done = self._q("SELECT COALESCE(SUM(c.n), 0) FROM chunks c WHERE c.id IN "
                       "(SELECT chunk FROM chunk_columns WHERE name = ?)", (column,))[0][0]
        return {"basis": basis, "points": int(done)}

    # --- chunks ----------------------------------------------------------
    def chunks(self, frames: range | None = None) -> list[tuple[int, int, int, int]]:
        """(chunk id, frame, n, first_point) in frame order."""
        rows = self._q("SELECT id, frame, n, first_point FROM chunks ORDER BY frame")
        if frames is not None:
            rows = [r for r in rows if r[1] in frames]
        return rows

    def add_frame(self, frame: int, columns: dict[str, np.ndarray], seconds: float) -> int:
        """Commit frame `frame`'s new points (the stored POINT_COLUMNS) and its
        frames row in one transaction; returns the point count."""
        n = int(columns["position"].shape[0])
        with self.transaction() as c:
            try:
                if n:
                    first = int(c.execute("SELECT COALESCE(SUM(n), 0) FROM chunks").fetchone()[0])
                    cid = c.execute("INSERT INTO chunks(frame, n, first_point) VALUES (?, ?, ?)",
                                    (frame, n, first)).lastrowid
                    for name, (dtype, width) in schema.POINT_COLUMNS.items():
                        codec, blob = encode_column(np.asarray(columns[name], dtype))
                        c.execute("INSERT INTO chunk_columns VALUES (?, ?, ?, ?, ?, ?)",
                                  (cid, name, dtype, width, codec, blob))
                    p = columns["position"]
                    lo, hi = p.min(axis=0).astype(float), p.max(axis=0).astype(float)
                    c.execute("INSERT INTO chunk_bounds VALUES (?, ?, ?, ?, ?, ?, ?)",
                              (cid, lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
                c.execute("INSERT INTO frames VALUES (?, ?, ?, ?)", (frame, n, float(seconds), _now()))
            except sqlite3.IntegrityError:
                raise DatabaseError(f"frame {frame} is already in the database", self.path) from None
        return n

    def read_chunk_columns(self, chunk_id: int, n: int, names: Sequence[str]) -> dict[str, np.ndarray]:
        """Stored point columns of one chunk, decoded to their stored dtypes."""
        out = {}
        for name in names:
            rows = self._q("SELECT dtype, width, codec, data FROM chunk_columns WHERE chunk = ? AND name = ?",
                           (chunk_id, name))
            if not rows:
                raise DatabaseError(f"a point chunk has no '{name}' column (corrupt database?)", self.path)
            dtype, width, codec, blob = rows[0]
            out[name] = decode_column(codec, blob, dtype, n, width, str(self.path))
        return out

    def chunks_with_column(self, name: str) -> set[int]:
        """Ids of the chunks that hold an extra column `name` (e.g. sky_cells)."""
        return {r[0] for r in self._q("SELECT chunk FROM chunk_columns WHERE name = ?", (name,))}

    def write_chunk_column(self, name: str, dtype: str, width: int, columns: dict[int, np.ndarray],
                           meta: dict[str, str] | None = None) -> None:
        """Commit an extra per-chunk column (not a POINT_COLUMNS one) of several
        chunks, and meta rows with it, in one transaction (a resumable stage's batch)."""
        if name in schema.POINT_COLUMNS:
            raise ValueError(f"'{name}' is a stored point column, written only by add_frame")
        with self.transaction() as c:
            for chunk, values in columns.items():
                codec, blob = encode_column(np.asarray(values, dtype))
                c.execute("INSERT OR REPLACE INTO chunk_columns VALUES (?, ?, ?, ?, ?, ?)",
                          (chunk, name, dtype, int(width), codec, blob))
            if meta:
                c.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", list(meta.items()))

    def set_meta(self, rows: dict[str, str]) -> None:
        """Insert or replace meta rows in one transaction."""
        with self.transaction() as c:
            c.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", list(rows.items()))

    def chunks_in_box(self, lo: Sequence[float], hi: Sequence[float]) -> list[int]:
        """Ids of chunks whose bounds meet the box [lo, hi] (R*Tree query)."""
        rows = self._q("SELECT id FROM chunk_bounds WHERE max_x >= ? AND min_x <= ? AND max_y >= ? AND min_y <= ? "
                       "AND max_z >= ? AND min_z <= ?", (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
        return sorted(r[0] for r in rows)

    # --- colourings ------------------------------------------------------
    def colourings(self) -> list[dict[str, Any]]:
        """Every colouring, oldest first, with how many points it has coloured."""
        out = []
        for cid, key, fp, lod, mu, el, eps, backend, created, completed in self._q(
                "SELECT id, key, sky_fingerprint, lod, mu, elements, epsilon, backend, created, completed "
                "FROM colourings ORDER BY id"):
            done = self._q("SELECT COALESCE(SUM(c.n), 0) FROM chunks c WHERE c.id IN "
                           "(SELECT chunk FROM colour_columns WHERE colouring = ? AND name = 'sky_lux')", (cid,))[0][0]
            out.append({"id": cid, "key": key, "sky_fingerprint": fp, "lod": bool(lod), "mu": mu, "elements": el,
                        "epsilon": eps, "backend": backend, "points_coloured": int(done), "created": created,
                        "completed": completed})
        return out

    def _colouring_row(self, colouring: str | None) -> tuple[int, str, str]:
        """(id, key, sky_toml) of a named colouring, or the latest complete one."""
        if colouring is None:
            rows = self._q("SELECT id, key, sky_toml FROM colourings WHERE completed IS NOT NULL ORDER BY id DESC LIMIT 1")
            if not rows:
                raise DatabaseError("the database has no colours; run `skypoint preprocess ... --sky SKY.toml`",
                                    self.path)
        else:
            rows = self._q("SELECT id, key, sky_toml, completed FROM colourings WHERE key = ? OR CAST(id AS TEXT) = ?",
                           (colouring, str(colouring)))
            if not rows:
                raise DatabaseError(f"no colouring '{colouring}' in the database", self.path)
            if rows[0][3] is None:
                raise DatabaseError(f"colouring '{colouring}' is incomplete; rerun `skypoint preprocess` to finish it",
                                    self.path)
        return rows[0][:3]

    def sky(self, colouring: str | None = None):
        """The Sky of a colouring (default: the latest complete one), or None
        if the database has no colours."""
        import tomllib

        from skypoint.sky import sky_from_dict

        if colouring is None and not self._q("SELECT 1 FROM colourings WHERE completed IS NOT NULL"):
            return None
        _, _, text = self._colouring_row(colouring)
        return sky_from_dict(tomllib.loads(text))

    def sky_toml(self, colouring: str | None = None) -> str | None:
        """The sky file text a colouring was made with (default: the latest
        complete one), or None if the database has no colours."""
        if colouring is None and not self._q("SELECT 1 FROM colourings WHERE completed IS NOT NULL"):
            return None
        return self._colouring_row(colouring)[2]

    def find_colouring(self, key: str) -> dict[str, Any] | None:
        return next((c for c in self.colourings() if c["key"] == key), None)

    def begin_colouring(self, key: str, sky_fingerprint: str, lod: bool, mu: float | None, elements: int,
                        epsilon: float | None, sky_toml: str, backend: str) -> int:
        """Id of the colouring `key`, created if new (resuming an unfinished one)."""
        have = self.find_colouring(key)
        if have is not None:
            return int(have["id"])
        with self.transaction() as c:
            return int(c.execute("INSERT INTO colourings(key, sky_fingerprint, lod, mu, elements, epsilon, sky_toml, "
                                 "backend, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                 (key, sky_fingerprint, int(lod), mu, elements, epsilon, sky_toml, backend,
                                  _now())).lastrowid)

    def coloured_chunks(self, colouring_id: int) -> set[int]:
        return {r[0] for r in self._q("SELECT chunk FROM colour_columns WHERE colouring = ? AND name = 'sky_lux'",
                                      (colouring_id,))}

    def write_colours(self, colouring_id: int, colours: dict[int, dict[str, np.ndarray]]) -> None:
        """Commit the colour columns of several point chunks in one transaction."""
        with self.transaction() as c:
            for chunk, cols in colours.items():
                for name, (dtype, width) in schema.COLOUR_COLUMNS.items():
                    if name not in cols and name in schema.OPTIONAL_COLOUR_COLUMNS:
                        cols = {**cols, name: np.zeros(len(cols["sky_lux"]), dtype)}
                    codec, blob = encode_column(np.asarray(cols[name], dtype))
                    c.execute("INSERT INTO colour_columns VALUES (?, ?, ?, ?, ?, ?, ?)",
                              (colouring_id, chunk, name, dtype, width, codec, blob))

    def complete_colouring(self, colouring_id: int) -> None:
        with self.transaction() as c:
            c.execute("UPDATE colourings SET completed = ? WHERE id = ?", (_now(), colouring_id))

    def make_latest(self, colouring_id: int) -> int:
        """Renumber a complete colouring after every other, so it is the one
        readers take by default; returns its new id (one transaction)."""
        with self.transaction() as c:
            top = int(c.execute("SELECT MAX(id) FROM colourings").fetchone()[0])
            if top == colouring_id:
                return colouring_id
            new = top + 1
            c.execute("UPDATE colourings SET id = ? WHERE id = ?", (new, colouring_id))
            c.execute("UPDATE colour_columns SET colouring = ? WHERE colouring = ?", (new, colouring_id))
        return new

    # --- reading points --------------------------------------------------
    def iter_chunks(self, fields: Sequence[str], colouring: str | None = None,
                    frames: range | None = None) -> Iterator[dict[str, np.ndarray]]:
        """One dict of `fields` per stored chunk, in frame order (bounded memory).

        Fields: position (n,3) f32 m, normal (n,3) f32 unit, albedo (n,3) f32
        linear, triangle (n,) i32, frame (n,) i32, nearest_distance (n,) f32 m,
        footprint (n,) f32 m^2, cos_view (n,) f32, and with a colouring sky_lux,
        sun_lux, indirect_lux (0 in a colouring made without it), lux = their
        sum (n,) f32 lux, rgb (n,3) f32 cd/m^2, elements_used (n,) i32.
        """
        unknown = [f for f in fields if f not in schema.FIELDS]
        if unknown:
            raise DatabaseError(f"unknown point field(s) {', '.join(unknown)}; known: {', '.join(schema.FIELDS)}",
                                self.path)
        colour_id = None
        if any(f in schema.COLOUR_FIELDS for f in fields):
            colour_id = self._colouring_row(colouring)[0]
        stored = {"normal": "normal_oct"}
        for cid, frame, n, _ in self.chunks(frames):
            names = sorted({stored.get(f, f) for f in fields if f in schema.POINT_FIELDS and f != "frame"})
            cols = self.read_chunk_columns(cid, n, names)
            out: dict[str, np.ndarray] = {}
            if colour_id is not None:
                light = self._read_colours(colour_id, cid, n)
            for f in fields:
                if f == "frame":
                    out[f] = np.full(n, frame, np.int32)
                elif f == "normal":
                    out[f] = decode_octahedral(cols["normal_oct"])
                elif f == "cos_view":
                    out[f] = cols[f].astype(np.float32)
                elif f == "lux":
                    out[f] = light["sky_lux"] + light["sun_lux"] + light["indirect_lux"]
                elif f in schema.COLOUR_FIELDS:
                    out[f] = light[f]
                else:
                    out[f] = cols[f]
            yield out

    def colouring_id(self, colouring: str | None = None) -> int:
        """Id of the colouring `colouring` (key or id), or of the latest
        complete one; DatabaseError as for reading its colours."""
        return int(self._colouring_row(colouring)[0])

    def chunk_index(self, colouring_id: int | None = None) -> np.ndarray:
        """(c, 9) float64 rows [chunk id, frame, n, min x, y, z, max x, y, z]
        of the committed chunks (with colouring_id, those it has coloured),
        by id: rows of the chunk table and the R*Tree, no point data, so a
        streaming reader opens in the same time whatever the points."""
        sql = ("SELECT c.id, c.frame, c.n, b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z "
               "FROM chunks c JOIN chunk_bounds b ON b.id = c.id")
        args: tuple = ()
        if colouring_id is not None:
            sql += " WHERE c.id IN (SELECT chunk FROM colour_columns WHERE colouring = ? AND name = 'sky_lux')"
            args = (colouring_id,)
        rows = self._q(sql + " ORDER BY c.id", args)
        return np.asarray(rows, np.float64).reshape(-1, 9)

    def read_chunk_points(self, chunk: int, n: int) -> dict[str, np.ndarray]:
        """One chunk's position (n, 3) f32, normal (n, 3) f32 unit and
        footprint (n,) f32 (what a renderer's PointCloud is made of)."""
        cols = self.read_chunk_columns(chunk, n, ["footprint", "normal_oct", "position"])
        return {"position": cols["position"], "normal": decode_octahedral(cols["normal_oct"]),
                "footprint": cols["footprint"]}

    def read_chunk_light(self, colouring_id: int, chunk: int, n: int) -> dict[str, np.ndarray]:
        """One chunk's stored colour columns (sky_lux, sun_lux, rgb,
        elements_used) in colouring colouring_id."""
        return self._read_colours(colouring_id, chunk, n)

    def _read_colours(self, colouring_id: int, chunk: int, n: int) -> dict[str, np.ndarray]:
        rows = self._q("SELECT name, dtype, width, codec, data FROM colour_columns WHERE colouring = ? AND chunk = ?",
                       (colouring_id, chunk))
        out = {name: decode_column(codec, blob, dtype, n, width, str(self.path))
               for name, dtype, width, codec, blob in rows}
        for name in schema.OPTIONAL_COLOUR_COLUMNS:
            if name not in out and "sky_lux" in out:
                out[name] = np.zeros(n, schema.COLOUR_COLUMNS[name][0]).astype(np.float32)
        if set(out) != set(schema.COLOUR_COLUMNS):
            raise DatabaseError("a colour chunk is missing (corrupt database?)", self.path)
        return out

    def read(self, fields: Sequence[str], colouring: str | None = None,
             frames: range | None = None) -> dict[str, np.ndarray]:
        """iter_chunks concatenated (empty arrays of the right shape if no points).
        A field's chunks are let go once it is joined, so the peak is the
        points once plus the largest field, not twice the points."""
        parts = list(self.iter_chunks(fields, colouring, frames))
        if not parts:
            return {f: _empty(f) for f in fields}
        return {f: np.concatenate([p.pop(f) for p in parts]) for f in dict.fromkeys(fields)}


def _empty(field: str) -> np.ndarray:
    wide = {"position", "normal", "albedo", "rgb"}
    dtype = np.int32 if field in ("triangle", "frame", "elements_used") else np.float32
    return np.zeros((0, 3) if field in wide else (0,), dtype)
