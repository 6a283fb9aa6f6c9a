"""Frame writers for `export`: H.264 MP4 (PyAV), PNG sequences (Pillow) and
linear HDR EXR sequences (OpenEXR: R, G, B in cd/m^2 plus a lux channel).

Nothing half-written remains: an MP4 is encoded into a temporary file beside
the target and renamed when complete; every PNG/EXR frame is written to a
temporary name and renamed, so a folder only ever holds whole frames.
Writers are chosen by name (FORMATS); an unknown one is an InputError.
"""
from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from skypoint.errors import InputError, OutputError

FORMATS = ("mp4", "png", "exr")


def _fail(exc: OSError, path: Path) -> OutputError:
    return OutputError(f"cannot write: {exc.strerror or exc}", path)


def even_pad(image: np.ndarray) -> np.ndarray:
    """(h, w, 3) uint8 padded by repeating the last row/column to even sizes,
    as yuv420p needs (half-resolution chroma)."""
    h, w = image.shape[:2]
    return np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


class MP4Writer:
    """H.264 (libx264, yuv420p) MP4 of sRGB uint8 frames at `fps`.
    Odd sizes are padded by one edge row/column (with a warning)."""

    def __init__(self, path: str | Path, fps: float, resolution: tuple[int, int], crf: int = 18):
        import av
        from fractions import Fraction

        self.path = Path(path)
        w, h = resolution
        if w % 2 or h % 2:
            warnings.warn(f"{self.path}: {w}x{h} is odd; H.264 yuv420p needs even sizes, "
                          f"padding to {w + w % 2}x{h + h % 2}")
        try:
            fd, tmp = tempfile.mkstemp(suffix=".mp4", prefix=f".{self.path.stem}-", dir=self.path.parent or ".")
            os.close(fd)
        except OSError as exc:
            raise _fail(exc, self.path) from None
        self._tmp = Path(tmp)
        self._container = av.open(str(self._tmp), mode="w", format="mp4")
        rate = Fraction(fps).limit_denominator(1001)
        self._stream = self._container.add_stream("libx264", rate=rate)
        self._stream.width, self._stream.height = w + w % 2, h + h % 2
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": "veryfast"}
        self.frames = 0

    def write(self, srgb: np.ndarray) -> None:
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(even_pad(srgb)), format="rgb24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames += 1

    def close(self) -> None:
        """Flush, close and rename into place."""
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        try:
            os.replace(self._tmp, self.path)
        except OSError as exc:
            self.abort()
            raise _fail(exc, self.path) from None

    def abort(self) -> None:
        """Drop the partial file."""
        try:
            self._container.close()
        except Exception:  # already closed or broken: the file goes anyway
            pass
        self._tmp.unlink(missing_ok=True)


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _fail(exc, path) from None


def write_png(path: str | Path, srgb: np.ndarray) -> None:
    """One (h, w, 3) uint8 sRGB PNG, written whole or not at all."""
    from PIL import Image

    _atomic_write(Path(path), lambda tmp: Image.fromarray(srgb).save(tmp, format="PNG"))


def write_exr(path: str | Path, linear: np.ndarray, lux: np.ndarray | None = None) -> None:
    """One linear HDR EXR: R, G, B float32 cd/m^2 (h, w) and, if given, a
    `lux` channel (h, w) float32 illuminance (0 where the sky shows)."""
    import OpenEXR

    channels = {c: np.ascontiguousarray(linear[..., i], np.float32) for i, c in enumerate("RGB")}
    if lux is not None:
        channels["lux"] = np.ascontiguousarray(lux, np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}

    def write(tmp: Path) -> None:
        with OpenEXR.File(header, channels) as f:
            f.write(str(tmp))

    _atomic_write(Path(path), write)


def read_exr(path: str | Path) -> dict[str, np.ndarray]:
    """Channels of an EXR file by name, float32 (h, w) each (tests, tools)."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: np.asarray(ch.pixels, np.float32) for name, ch in f.channels().items()}


class SequenceWriter:
    """A folder of frame_00000.png / .exr files, one per frame number."""

    def __init__(self, folder: str | Path, fmt: str):
        self.folder, self.fmt = Path(folder), fmt
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _fail(exc, self.folder) from None
        if not os.access(self.folder, os.W_OK):
            raise OutputError("cannot write: folder is not writable", self.folder)
        self.frames = 0

    def name(self, k: int) -> Path:
        return self.folder / f"frame_{k:05d}.{self.fmt}"


def check_format(fmt: str, out: str | Path) -> str:
    """The writer name for --format, or, when None, for the output: mp4 for
    *.mp4, png for a folder (no extension, or an existing folder). Any other
    extension without --format is an InputError listing the known ones."""
    if fmt is None:
        suffix = Path(out).suffix.lower()
        if suffix not in ("", ".mp4") and not Path(out).is_dir():
            raise InputError(f"unknown output extension '{Path(out).suffix}'; known: .mp4 (a video), or a folder "
                             "name without one for png/exr frames (or give --format png|exr)", out)
        fmt = "mp4" if suffix == ".mp4" else "png"
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise InputError(f"unknown format '{fmt}'; valid: {', '.join(FORMATS)}", out)
    return fmt
