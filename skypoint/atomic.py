"""Output files written whole or not at all (docs/reliability.md#outputs).

PartialFile: a temporary `.NAME.XXXX.partial.EXT` beside the target, given
the umask's mode, flock-ed while written, verified (size or read back),
fsynced and renamed into place; removed on any error. A killed run cannot
remove it: the next run writing the same target removes it once no process
holds its lock. A full disk is an OutputError of one line.
"""
from __future__ import annotations

import contextlib
import errno
import glob
import os
import tempfile
from pathlib import Path
from typing import Callable

from skypoint.errors import OutputError

try:
    import fcntl
except ImportError:  # not POSIX: stale temporaries are left for the user
    fcntl = None

#: Marks our temporaries: `.NAME.XXXXXXXX.partial.EXT`.
PARTIAL = ".partial"

#: verify(tmp): raises Incomplete("what is wrong") unless the file reads back whole.
Verify = Callable[[Path], None]


class Incomplete(Exception):
    """A verifier's finding: the written file does not read back whole."""


def umask_mode() -> int:
    """0o666 less the process umask: the mode `open()` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def output_error(exc: BaseException, target: str | os.PathLike) -> OutputError:
    """One line for a failed write; a full disk (or quota) says so."""
    if _no_space(exc, Path(target).parent):
        return OutputError("cannot write: no space left on the device", target)
    if isinstance(exc, OSError):
        return OutputError(f"cannot write: {exc.strerror or exc}", target)
    return OutputError(f"cannot write ({type(exc).__name__}: {exc})", target)


def _no_space(exc: BaseException, folder: Path) -> bool:
    """exc says the disk (or quota) is full: ENOSPC, or a library's own error
    (OpenEXR's RuntimeError) naming it, or none left after it."""
    code = getattr(exc, "errno", None)
    if code in (errno.ENOSPC, errno.EDQUOT):
        return True
    return code is None and (os.strerror(errno.ENOSPC) in str(exc) or _disk_full(folder))


def _disk_full(folder: Path) -> bool:
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return False
    return st.f_bavail * st.f_frsize < 1 << 16


def _try_lock(fd: int) -> bool:
    if fcntl is None:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:     # no flock here: treat as ours
        return True
    return True


def remove_stale(folder: Path, pattern: str) -> int:
    """Remove our temporaries in `folder` matching `pattern` (a glob of
    `.NAME.*.partial.EXT` names) that no running process holds; their count."""
    if fcntl is None:
        return 0
    removed = 0
    for name in glob.glob(glob.escape(str(folder)) + os.sep + pattern):
        try:
            fd = os.open(name, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
        except OSError:
            continue
        try:
            if _try_lock(fd):
                with contextlib.suppress(OSError):
                    os.unlink(name)
                    removed += 1
        finally:
            os.close(fd)
    return removed


def stale_pattern(target: Path) -> str:
    return f".{glob.escape(target.name)}.*{PARTIAL}{target.suffix}"


class PartialFile:
    """The temporary of one output: write to `.tmp`, then commit() or discard().
    As a context manager: commit on success (with `verify`), discard on error.
    clean: first remove stale temporaries of this target (SequenceWriter
    cleans its whole folder once instead)."""

    def __init__(self, target: str | os.PathLike, verify: Verify | None = None, clean: bool = True):
        self.target, self.verify = Path(target), verify
        folder = self.target.parent
        if clean:
            remove_stale(folder, stale_pattern(self.target))
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.target.name}.", suffix=f"{PARTIAL}{self.target.suffix}",
                                       dir=folder)
        except OSError as exc:
            raise output_error(exc, self.target) from None
        self._fd, self.tmp = fd, Path(tmp)
        try:
            os.fchmod(fd, umask_mode())     # mkstemp makes 0600
            _try_lock(fd)
        except OSError as exc:
            self.discard()
            raise output_error(exc, self.target) from None

    def commit(self) -> None:
        """Verify, fsync and rename into place; OutputError (and nothing left)
        if the file is incomplete or cannot be written."""
        try:
            if self.tmp.stat().st_size == 0:
                raise Incomplete("empty")
            if self.verify is not None:
                self.verify(self.tmp)
            os.fsync(self._fd)          # the data, before the name points at it
            os.replace(self.tmp, self.target)
        except BaseException as exc:
            error = incomplete(self.target, str(exc)) if isinstance(exc, Incomplete) else None  # before space frees
            self.discard()
            if error is not None:
                raise error from None
            if isinstance(exc, OutputError) or not isinstance(exc, Exception):
                raise
            raise output_error(exc, self.target) from None
        self._close()

    def discard(self) -> None:
        with contextlib.suppress(OSError):
            self.tmp.unlink()
        self._close()

    def _close(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, kind, exc, tb) -> bool:
        if exc is None:
            self.commit()
            return False
        self.discard()
        if isinstance(exc, OutputError) or not isinstance(exc, Exception):
            return False
        if isinstance(exc, OSError) or _no_space(exc, self.target.parent):
            raise output_error(exc, self.target) from None
        return False


def incomplete(target: Path, what: str) -> OutputError:
    """The OutputError of a file that does not read back whole."""
    full = "; no space left on the device" if _disk_full(target.parent) else ""
    return OutputError(f"cannot write: the file came out incomplete ({what}){full}", target)


def verify_npz(names: list[str] | None = None) -> Verify:
    """A verifier of an .npz: the zip reads back whole (CRCs) and holds `names`."""
    def verify(tmp: Path) -> None:
        import zipfile

        try:
            with zipfile.ZipFile(tmp) as z:
                bad = z.testzip()
                have = {n[:-4] for n in z.namelist()}
        except (zipfile.BadZipFile, OSError, EOFError) as exc:
            raise Incomplete(f"not a whole .npz: {exc}") from None
        if bad is not None:
            raise Incomplete(f"array {bad} is damaged")
        missing = set(names or ()) - have
        if missing:
            raise Incomplete(f"arrays {', '.join(sorted(missing))} are missing")
    return verify
