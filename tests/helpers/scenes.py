"""Small analytic scenes shared by the illuminance tests (and tests of them)."""
from __future__ import annotations

import numpy as np

from skypoint.scene import make_scene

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
