"""What the tests share (no test module imports another): the repository and
city-model paths, the `python -m skypoint` runner and the tiny database of the
CLI tests, the CIE sky's scipy reference, and small analytic scenes for the
illuminance tests."""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy import integrate

from skypoint.scene import make_scene
from skypoint.sky.cie import CIE_TYPES

REPO = Path(__file__).resolve().parent.parent


def _city_models() -> Path:
    """SKYPOINT_CITIES, else shared/data/cities beside this checkout, else
    beside the checkout it was cloned from or is a worktree of (a scratch clone
    or a `git worktree` has no shared/ of its own)."""
    if "SKYPOINT_CITIES" in os.environ:
        return Path(os.environ["SKYPOINT_CITIES"])
    here = REPO.parent / "shared" / "data" / "cities"
    if here.is_dir():
        return here
    origin = subprocess.run(["git", "-C", str(REPO), "config", "--get", "remote.origin.url"],
                            capture_output=True, text=True).stdout.strip()
    common = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--path-format=absolute", "--git-common-dir"],
                            capture_output=True, text=True).stdout.strip()
    for checkout in (origin, common and str(Path(common).parent)):
        if checkout and Path(checkout).is_dir():
            beside = Path(checkout).resolve().parent / "shared" / "data" / "cities"
            if beside.is_dir():
                return beside
    return here


CITIES = _city_models()


# --- the command line ------------------------------------------------------------
def skypoint(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, cwd=cwd)


def make_tiny_db(folder: Path, sky: bool = True, path_override=None, extra: tuple[str, ...] = ()) -> Path:
    """The townscape's first 24 frames (every 4th) at 160x96, preprocessed with 32 sky elements
    (extra: more preprocess arguments)."""
    from skypoint.samples.townscape import townscape_sample
    from skypoint.samples.writer import write_sample

    s = townscape_sample()
    p = s.path
    p2 = path_override or dataclasses.replace(p, eyes=p.eyes[:24:4], targets=p.targets[:24:4], resolution=(160, 96))
    files = write_sample(dataclasses.replace(s, path=p2), folder)
    db = folder / "t.db"
    args = ["preprocess", str(files["scene"]), "--path", str(files["path"]), "--db", str(db), "--elements", "32", "--quiet"]
    if sky:
        args += ["--sky", str(files["sky"])]
    r = skypoint(*args, *extra)
    assert r.returncode == 0, r.stderr
    return db


# --- the CIE sky's reference -----------------------------------------------------
SUN_ALT, SUN_AZ = 35.0, 160.0


def scalar_relative(t: int, z: float, a: float, zs: float, az_s: float) -> float:
    """L/Lz written out from ISO 15469 with math only: the reference."""
    p = CIE_TYPES[t]
    phi = 1.0 + p.a * math.exp(p.b / math.cos(z)) if z < math.pi / 2 else 1.0
    phi0 = 1.0 + p.a * math.exp(p.b)
    cos_chi = math.cos(zs) * math.cos(z) + math.sin(zs) * math.sin(z) * math.cos(a - az_s)
    chi = math.acos(max(-1.0, min(1.0, cos_chi)))
    f = 1 + p.c * (math.exp(p.d * chi) - math.exp(p.d * math.pi / 2)) + p.e * cos_chi**2
    fz = 1 + p.c * (math.exp(p.d * zs) - math.exp(p.d * math.pi / 2)) + p.e * math.cos(zs) ** 2
    return f * phi / (fz * phi0)


def scipy_horizontal(t: int, zs: float, az_s: float) -> float:
    """integral of (L/Lz) cos Z sin Z dZ dA, with breakpoints at the sun's cusp."""
    def f(z, a):
        return scalar_relative(t, z, a, zs, az_s) * math.cos(z) * math.sin(z)
    value, _ = integrate.nquad(f, [[0.0, math.pi / 2], [0.0, 2 * math.pi]],
                               opts=[{"points": [zs], "epsrel": 1e-10, "limit": 200},
                                     {"points": [az_s], "epsrel": 1e-10, "limit": 200}])
    return value


# --- small analytic scenes -------------------------------------------------------

BOX_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                      [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    return v, BOX_FACES.copy()


def merge(*parts):
    vs, ts, off = [], [], 0
    for v, t in parts:
        vs.append(v), ts.append(t + off)
        off += len(v)
    return make_scene(np.vstack(vs), np.vstack(ts))


def ground(half: float, z: float = 0.0):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], float)
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def canyon(width: float, height: float, half_length: float):
    """Two 1 m thick walls along x at y = +-width/2, on a ground plane."""
    return merge(box((-half_length, -width / 2 - 1, 0), (half_length, -width / 2, height)),
                 box((-half_length, width / 2, 0), (half_length, width / 2 + 1, height)),
                 ground(2 * half_length))


def far_triangle():
    """A scene that obstructs nothing near the origin (the engine needs one triangle)."""
    return make_scene(np.array([[5000, 5000, -10], [5001, 5000, -10], [5000, 5001, -10.]]), np.array([[0, 1, 2]]))


def canyon_end_error(width: float, height: float, half_length: float) -> float:
    """Bound on the finite canyon's view-factor error at the floor centre, relative:
    the top opening misses the sky beyond +-half_length (a parallel rectangle,
    exact formula) and each open end adds at most W*H/a^2 sr at cos Z <= H/a."""
    x, y = (width / 2) / height, half_length / height
    rect = 2 / np.pi * (x / np.sqrt(1 + x * x) * np.arctan(y / np.sqrt(1 + x * x))
                        + y / np.sqrt(1 + y * y) * np.arctan(x / np.sqrt(1 + y * y)))
    infinite = width / np.sqrt(width**2 + 4 * height**2)
    ends = 2 * width * height / half_length**2 * (height / half_length) / np.pi
    return (abs(rect - infinite) + ends) / infinite


def roof_with_opening(half_x: float, half_y: float, height: float, extent: float):
    """A horizontal roof at `height` spanning [-extent, extent]^2 with a
    rectangular opening [-half_x, half_x] x [-half_y, half_y] (four plates)."""
    def plate(x0, x1, y0, y1):
        v = np.array([[x0, y0, height], [x1, y0, height], [x1, y1, height], [x0, y1, height]], float)
        return v, np.array([[0, 1, 2], [0, 2, 3]])

    e = extent
    return merge(plate(-e, e, half_y, e), plate(-e, e, -e, -half_y),
                 plate(-e, -half_x, -half_y, half_y), plate(half_x, e, -half_y, half_y))


def corner_view_factor(a: float, b: float, h: float) -> float:
    """View factor from a horizontal differential area to a parallel a x b
    rectangle h above it with one corner straight overhead (Howell's catalogue
    of configuration factors, B-2)."""
    x, y = a / h, b / h
    sx, sy = np.sqrt(1 + x * x), np.sqrt(1 + y * y)
    return float((x / sx * np.arctan(y / sx) + y / sy * np.arctan(x / sy)) / (2 * np.pi))
