"""The camera flythrough: per-frame eye, target, view and projection.

Path files are JSON (schema in DESIGN.md): `resolution` [w, h], `fov_y`
(degrees, vertical), `near`, `far`, `fps`, and either `cameras` (one
`{eye, target}` per frame) or `keyframes` (>= 2) with `frames` and
`interpolation` (`catmull-rom` or `linear`). Up is +z. Path files are in the
scene's world coordinates (as authored in a GIS); a CameraPath in use is local
to the scene's origin: load_path(...).relative_to(scene.origin), and
to_world(origin) before writing one out.

Images are stored top row first; pixel (row r, column c) has its centre at
NDC x = (c + 0.5) / w * 2 - 1, y = 1 - (r + 0.5) / h * 2.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from skypoint.camera.view import View
from skypoint.errors import InputError
from skypoint.validate import MAX_COORDINATE_M, check_keys, load_json, number

#: Nearest near plane (m): float32 positions step ~8 mm at 65,536 m from the origin.
MIN_NEAR_M = 0.01
#: Largest far / near: a 24-bit depth buffer gives eye depth z to z / near * 2^-24
#: relative, which at far must stay within the coverage rule's 0.5 % (0.005 * 2^24).
MAX_FAR_OVER_NEAR = 80_000
#: Farthest far plane (m): no two points within MAX_COORDINATE_M are farther apart (2 * sqrt(3) * 1e7).
MAX_FAR_M = 4e7
#: Widest fov_y (degrees): a pinhole image's edge pixel subtends cos^3(fov_y / 2) of the
#: centre pixel's solid angle, under 2 % past 150, while the LOD and surfel sizes follow the centre.
MAX_FOV_Y_DEG = 150.0

PATH_KEYS = ("resolution", "fov_y", "near", "far", "fps", "cameras", "keyframes", "frames", "interpolation")
CAMERA_KEYS = ("eye", "target")
INTERPOLATIONS = ("catmull-rom", "linear")


@dataclass(frozen=True)
class CameraPath:
    """A known camera path.

    eyes, targets: (F, 3) float64 metres.
    resolution: (width, height) pixels. fov_y: vertical field of view, degrees.
    near, far: clip distances (m). fps: playback rate.
    """

    eyes: np.ndarray
    targets: np.ndarray
    resolution: tuple[int, int]
    fov_y: float
    near: float
    far: float
    fps: float
    source: str = "<memory>"

    @property
    def n_frames(self) -> int:
        return int(self.eyes.shape[0])

    @property
    def aspect(self) -> float:
        return self.resolution[0] / self.resolution[1]

    @property
    def centre_pixel_solid_angle(self) -> float:
        """Solid angle (sr) of the pixel at the image centre: the LOD rule's alpha is 1 / this."""
        t = np.tan(np.radians(self.fov_y) / 2)
        return float((2 * t * self.aspect / self.resolution[0]) * (2 * t / self.resolution[1]))

    @property
    def polyline(self) -> np.ndarray:
        """(F, 3) eye positions in order: the trajectory for nearest-distance queries."""
        return self.eyes

    def camera(self, k: int) -> View:
        """Frame k's camera (skypoint.camera.view.View: the one home of the camera maths)."""
        return View.from_path(self, k)

    def basis(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors of frame k's camera."""
        return self.camera(k).basis()

    def view_matrix(self, k: int) -> np.ndarray:
        """(4, 4) float64 world -> camera (OpenGL: camera looks down -z)."""
        return self.camera(k).view_matrix()

    def projection_matrix(self, k: int = 0) -> np.ndarray:
        """(4, 4) float64 camera -> clip, OpenGL convention (depth -1..1)."""
        return self.camera(k).projection_matrix()

    def view_projection(self, k: int) -> np.ndarray:
        """(4, 4) float64 world -> clip (a writeable copy of View.view_projection's)."""
        return self.camera(k).view_projection().copy()

    def pixel_directions(self, k: int, rows: np.ndarray | None = None, cols: np.ndarray | None = None) -> np.ndarray:
        """Unit world directions through pixel centres; (h, w, 3) for the whole
        image, or (N, 3) for given pixel rows/cols (top row = 0)."""
        w, h = self.resolution
        if rows is None or cols is None:
            rows, cols = np.mgrid[0:h, 0:w]
        x = (np.asarray(cols) + 0.5) / w * 2 - 1
        y = 1 - (np.asarray(rows) + 0.5) / h * 2
        t = np.tan(np.radians(self.fov_y) / 2)
        right, up, fwd = self.basis(k)
        d = fwd + (x * t * self.aspect)[..., None] * right + (y * t)[..., None] * up
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def relative_to(self, origin) -> "CameraPath":
        """This path with eyes and targets relative to `origin` (world -> a
        scene's local coordinates); itself for origin zero (bit for bit)."""
        o = np.asarray(origin, np.float64).reshape(3)
        if not o.any():
            return self
        return replace(self, eyes=self.eyes - o, targets=self.targets - o)

    def to_world(self, origin) -> "CameraPath":
        """The inverse of relative_to: local -> world coordinates."""
        o = np.asarray(origin, np.float64).reshape(3)
        if not o.any():
            return self
        return replace(self, eyes=self.eyes + o, targets=self.targets + o)

    def fingerprint(self) -> str:
        """Stable hash of everything that decides which points are acquired."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.eyes, np.float64).tobytes())
        h.update(np.ascontiguousarray(self.targets, np.float64).tobytes())
        h.update(json.dumps([list(self.resolution), self.fov_y, self.near, self.far]).encode())
        return h.hexdigest()[:32]

    def to_json(self) -> dict[str, Any]:
        """The explicit per-frame form of this path."""
        return {"resolution": list(self.resolution), "fov_y": self.fov_y, "near": self.near, "far": self.far,
                "fps": self.fps, "cameras": [{"eye": e.tolist(), "target": t.tolist()}
                                             for e, t in zip(self.eyes, self.targets)]}


def interpolate(keys: np.ndarray, frames: int, method: str) -> np.ndarray:
    """Positions (frames, 3) along keyframes (K, 3) at even parameter steps.

    catmull-rom: the uniform Catmull-Rom spline through every keyframe, with
    end tangents from duplicated end points; linear: straight segments."""
    k = keys.shape[0]
    t = np.linspace(0.0, k - 1, frames)
    i = np.minimum(np.floor(t).astype(int), k - 2)
    s = (t - i)[:, None]
    if method == "linear":
        return keys[i] * (1 - s) + keys[i + 1] * s
    p = np.concatenate([keys[:1], keys, keys[-1:]])
    p0, p1, p2, p3 = p[i], p[i + 1], p[i + 2], p[i + 3]
    return 0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3)


def _vec3(value: Any, name: str, path: Path) -> np.ndarray:
    if not (isinstance(value, (list, tuple)) and len(value) == 3):
        raise InputError(f"'{name}' must be a list of 3 numbers, got {value!r}", path)
    v = np.array([number(x, name, path) for x in value])
    if np.abs(v).max() > MAX_COORDINATE_M:
        raise InputError(f"'{name}' lies {np.abs(v).max():.3g} m from the origin, past {MAX_COORDINATE_M:.0e} m "
                         "(farther than any projected CRS reaches); is the path in another unit?", path)
    return v


def _cameras(items: Any, name: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(items, list):
        raise InputError(f"'{name}' must be a list of {{eye, target}}", path)
    eyes, targets = [], []
    for n, cam in enumerate(items):
        if not isinstance(cam, dict):
            raise InputError(f"{name}[{n}] must be an object with 'eye' and 'target'", path)
        check_keys(cam, CAMERA_KEYS, path, f"{name}[{n}]")
        for key in CAMERA_KEYS:
            if key not in cam:
                raise InputError(f"{name}[{n}] has no '{key}'", path)
        e, t = _vec3(cam["eye"], f"{name}[{n}].eye", path), _vec3(cam["target"], f"{name}[{n}].target", path)
        if np.linalg.norm(t - e) < 1e-9:
            raise InputError(f"{name}[{n}]: eye and target are the same point (zero-length view direction)", path)
        eyes.append(e)
        targets.append(t)
    return np.array(eyes).reshape(-1, 3), np.array(targets).reshape(-1, 3)


def path_from_dict(data: Any, path: str | Path = "<memory>") -> CameraPath:
    """Validate a parsed path file and build the CameraPath."""
    path = Path(path)
    if not isinstance(data, dict):
        raise InputError("a camera path must be a JSON object", path)
    check_keys(data, PATH_KEYS, path, "the camera path")
    for key in ("resolution", "fov_y", "near", "far", "fps"):
        if key not in data:
            raise InputError(f"missing '{key}'", path)
    res = data["resolution"]
    if not (isinstance(res, list) and len(res) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in res)):
        raise InputError(f"'resolution' must be [width, height] in whole pixels, got {res!r}", path)
    if min(res) <= 0:
        raise InputError(f"'resolution' must be positive, got {res!r}", path)
    fov = number(data["fov_y"], "fov_y", path, low=0, high=180, open_low=True, open_high=True)
    if fov > MAX_FOV_Y_DEG:
        raise InputError(f"'fov_y' must be at most {MAX_FOV_Y_DEG:g} degrees (wider, a pinhole image's edge pixels "
                         f"shrink to under 2 % of the centre's solid angle), got {data['fov_y']!r}", path)
    near = number(data["near"], "near", path, positive=True)
    far = number(data["far"], "far", path, positive=True)
    if far <= near:
        raise InputError(f"'far' ({far}) must be greater than 'near' ({near})", path)
    if near < MIN_NEAR_M:
        raise InputError(f"'near' must be at least {MIN_NEAR_M:g} m (float32 positions step ~8 mm 65 km from the "
                         f"origin), got {data['near']!r}", path)
    if far > MAX_FAR_M:
        raise InputError(f"'far' must be at most {MAX_FAR_M:.0e} m (the span of coordinates within "
                         f"{MAX_COORDINATE_M:.0e} m of the origin), got {data['far']!r}", path)
    if far > MAX_FAR_OVER_NEAR * near:
        raise InputError(f"'far' / 'near' is {far / near:.3g}, past {MAX_FAR_OVER_NEAR:,}: the 24-bit depth buffer "
                         "would not resolve depth at 'far' to the coverage test's 0.5 %; raise 'near' or lower 'far'",
                         path)
    fps = number(data["fps"], "fps", path, positive=True)
    if ("cameras" in data) == ("keyframes" in data):
        raise InputError("give either 'cameras' (one per frame) or 'keyframes' with 'frames'", path)
    if "cameras" in data:
        for key in ("frames", "interpolation"):
            if key in data:
                raise InputError(f"'{key}' goes with 'keyframes', not with 'cameras'", path)
        eyes, targets = _cameras(data["cameras"], "cameras", path)
        if len(eyes) < 1:
            raise InputError("'cameras' is empty", path)
    else:
        keys_e, keys_t = _cameras(data["keyframes"], "keyframes", path)
        if len(keys_e) < 2:
            raise InputError(f"a path needs at least 2 keyframes, got {len(keys_e)}", path)
        frames = data.get("frames")
        if not isinstance(frames, int) or isinstance(frames, bool) or frames < 1:
            raise InputError(f"'frames' must be a whole number >= 1, got {frames!r}", path)
        method = data.get("interpolation", "catmull-rom")
        if method not in INTERPOLATIONS:
            raise InputError(f"unknown interpolation '{method}'; valid: {', '.join(INTERPOLATIONS)}", path)
        eyes, targets = interpolate(keys_e, frames, method), interpolate(keys_t, frames, method)
        if np.any(np.linalg.norm(targets - eyes, axis=1) < 1e-9):
            raise InputError("the interpolated path has a frame whose eye equals its target", path)
    return CameraPath(eyes, targets, (res[0], res[1]), fov, near, far, fps, str(path))


def load_path(path: str | Path) -> CameraPath:
    """Read and validate a camera-path JSON file."""
    return path_from_dict(load_json(path), path)


def make_path(eyes: Sequence, targets: Sequence, resolution=(64, 64), fov_y=60.0, near=0.1, far=1000.0,
              fps=30.0) -> CameraPath:
    """A CameraPath from arrays (tests, samples)."""
    e = np.asarray(eyes, np.float64).reshape(-1, 3)
    t = np.asarray(targets, np.float64).reshape(-1, 3)
    return CameraPath(e, t, (int(resolution[0]), int(resolution[1])), float(fov_y), float(near), float(far), float(fps))
