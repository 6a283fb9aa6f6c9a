"""Exception types. Each carries the file it is about, so the command line can
print one line ``FILE:LINE: problem`` and exit non-zero (STYLE: errors subclass
the builtins and say the fix)."""
from __future__ import annotations

from os import PathLike


class SkypointError(Exception):
    """Base of every error skypoint raises on purpose."""

    def __init__(self, message: str, path: str | PathLike | None = None, line: int | None = None):
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:  # "scene.obj:12: face index 9 out of range"
        where = ""
        if self.path is not None:
            where = self.path + (f":{self.line}" if self.line is not None else "") + ": "
        return where + self.message


class InputError(SkypointError, ValueError):
    """A file or argument the user gave is missing, malformed or out of range."""


class GLUnavailableError(SkypointError, RuntimeError):
    """No OpenGL context could be made; the message says what to install."""


class ShaderError(SkypointError, RuntimeError):
    """A GLSL file failed to compile or link; names the file and line."""


class DatabaseError(SkypointError, RuntimeError):
    """A point database is corrupt, of another scene, or of a newer schema."""


class OutputError(SkypointError, OSError):
    """An output path cannot be written."""


class FarmError(SkypointError, ConnectionError):
    """A Dask scheduler does not answer, or a task failed on its cluster."""
