"""Frame writers for `export`: H.264 MP4 (PyAV), PNG sequences (Pillow) and
linear HDR EXR sequences (OpenEXR: R, G, B in cd/m^2 plus a lux channel).

Nothing half-written remains: an MP4 is encoded into a temporary file beside
the target, read back and renamed when complete; every PNG/EXR frame is
written to a temporary name, read back and renamed, so a folder only ever
holds whole frames (skypoint.atomic: umask modes, full disks, stale
temporaries of killed runs). Writers are chosen by name (FORMATS); an
unknown one is an InputError.
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from skypoint.atomic import PARTIAL, Incomplete, PartialFile, output_error, remove_stale
from skypoint.errors import InputError, OutputError

FORMATS = ("mp4", "png", "exr")


def _fail(exc: OSError, path: Path) -> OutputError:
    return output_error(exc, path)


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
        self.frames = 0
        self._partial = PartialFile(self.path, self._verify)
        self._tmp = self._partial.tmp
        try:
            self._container = av.open(str(self._tmp), mode="w", format="mp4")
        except OSError as exc:
            self._partial.discard()
            raise _fail(exc, self.path) from None
        rate = Fraction(fps).limit_denominator(1001)
        self._stream = self._container.add_stream("libx264", rate=rate)
        self._stream.width, self._stream.height = w + w % 2, h + h % 2
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": "veryfast"}

    def write(self, srgb: np.ndarray) -> None:
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(even_pad(srgb)), format="rgb24")
        try:
            for packet in self._stream.encode(frame):
                self._container.mux(packet)
        except OSError as exc:     # a full disk: av.error.OSError
            self.abort()
            raise _fail(exc, self.path) from None
        self.frames += 1

    def close(self) -> None:
        """Flush, close, read back and rename into place."""
        try:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
        except OSError as exc:
            self.abort()
            raise _fail(exc, self.path) from None
        self._partial.commit()

    def _verify(self, tmp: Path) -> None:
        import av

        try:
            with av.open(str(tmp)) as c:
                frames = c.streams.video[0].frames
        except (OSError, IndexError, av.error.FFmpegError) as exc:
            raise Incomplete(f"does not decode: {exc}") from None
        if frames and frames != self.frames:
            raise Incomplete(f"{frames} of {self.frames} frames")

    def abort(self) -> None:
        """Drop the partial file."""
        try:
            self._container.close()
        except Exception:  # already closed or broken: the file goes anyway
            pass
        self._partial.discard()


def _atomic_write(path: Path, write, verify=None, clean: bool = True) -> None:
    with PartialFile(path, verify, clean) as tmp:
        write(tmp)


def _verify_png(tmp: Path) -> None:
    from PIL import Image

    try:
        with Image.open(tmp) as im:
            im.verify()
    except Exception as exc:  # PIL raises many kinds for a cut file
        raise Incomplete(f"does not decode: {exc}") from None


def _verify_exr(tmp: Path) -> None:
    import OpenEXR

    try:
        with OpenEXR.File(str(tmp), separate_channels=True) as f:
            f.channels()
    except Exception as exc:  # OpenEXR raises RuntimeError/ValueError for a cut file
        raise Incomplete(f"does not decode: {exc}") from None


def write_png(path: str | Path, srgb: np.ndarray, clean: bool = True) -> None:
    """One (h, w, 3) uint8 sRGB PNG, written whole or not at all (clean:
    first remove stale temporaries of this name; SequenceWriter did)."""
    from PIL import Image

    _atomic_write(Path(path), lambda tmp: Image.fromarray(srgb).save(tmp, format="PNG"), _verify_png, clean)


def write_exr(path: str | Path, linear: np.ndarray, lux: np.ndarray | None = None, clean: bool = True) -> None:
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

    _atomic_write(Path(path), write, _verify_exr, clean)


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
        remove_stale(self.folder, f".frame_*{PARTIAL}.{fmt}")     # of killed runs
        self.frames = 0

    def name(self, k: int) -> Path:
        return self.folder / f"frame_{k:05d}.{self.fmt}"


class FrameSink:
    """Where a run of rendered frames goes, whatever the format: one MP4
    (frames in the order written; aborted, leaving nothing, when the run
    fails) or a folder of PNG / EXR files named by frame number, each
    written whole. `with FrameSink(...) as sink:` closes the MP4 at the end
    and aborts it on an exception."""

    def __init__(self, out: str | Path, fmt: str, fps: float, resolution: tuple[int, int]):
        self.fmt = fmt
        self.writer = MP4Writer(out, fps, resolution) if fmt == "mp4" else SequenceWriter(out, fmt)

    def srgb(self, k: int, image: np.ndarray) -> None:
        """Frame number k as (h, w, 3) uint8 sRGB (an mp4 or png sink)."""
        if self.fmt == "mp4":
            self.writer.write(image)
        else:
            write_png(self.writer.name(k), image, clean=False)

    def linear(self, k: int, linear: np.ndarray, lux: np.ndarray | None) -> None:
        """Frame number k as linear cd/m^2 (+ lux) (an exr sink)."""
        write_exr(self.writer.name(k), linear, lux, clean=False)

    def __enter__(self) -> "FrameSink":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.fmt != "mp4":
            return
        if exc_type is None:
            self.writer.close()
        else:
            self.writer.abort()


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
