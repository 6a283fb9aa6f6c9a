"""The background of point frames: the sky's own luminance towards each pixel
(DESIGN.md: pixels without geometry show the sky), tabulated once as a
latitude-longitude map so a frame only samples a texture (no GL here)."""
from __future__ import annotations

import numpy as np

from skypoint import defaults


def sky_map_directions(width: int) -> np.ndarray:
    """(width/2, width, 3) float64 unit directions of the map's texel centres:
    row i at zenith angle (i + 0.5)/h * pi, column j at azimuth (j + 0.5)/w * 2 pi
    clockwise from north (+y), east = +x."""
    h = width // 2
    zen = (np.arange(h) + 0.5) / h * np.pi
    az = (np.arange(width) + 0.5) / width * 2 * np.pi
    z, a = np.meshgrid(zen, az, indexing="ij")
    s = np.sin(z)
    return np.stack([s * np.sin(a), s * np.cos(a), np.cos(z)], axis=-1)


def sky_map(sky, width: int = defaults.POINTS.sky_map_width_px) -> np.ndarray:
    """(width/2, width, 3) float32 linear RGB cd/m^2 of `sky` (Sky.luminance x
    Sky.colour); None gives a black map. Below the horizon the sky model's own
    value (0 for CIE skies)."""
    dirs = sky_map_directions(width)
    if sky is None:
        return np.zeros(dirs.shape, np.float32)
    flat = dirs.reshape(-1, 3)
    lum = np.asarray(sky.luminance(flat), np.float64).reshape(-1, 1)
    rgb = lum * np.asarray(sky.colour(flat), np.float64).reshape(-1, 3)
    return rgb.reshape(dirs.shape).astype(np.float32)


def sample_sky_map(table: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Bilinear lookup (..., 3) of map `table` towards unit `directions` (..., 3),
    the same rule the resolve shader uses (repeat in azimuth, clamp in zenith)."""
    h, w = table.shape[:2]
    d = np.asarray(directions, np.float64)
    u = np.mod(np.arctan2(d[..., 0], d[..., 1]), 2 * np.pi) / (2 * np.pi) * w - 0.5
    v = np.clip(np.arccos(np.clip(d[..., 2], -1, 1)) / np.pi * h - 0.5, 0, h - 1)
    u0, v0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - u0)[..., None], (v - v0)[..., None]
    u0m, u1m = u0 % w, (u0 + 1) % w
    v1 = np.minimum(v0 + 1, h - 1)
    top = table[v0, u0m] * (1 - fu) + table[v0, u1m] * fu
    bot = table[v1, u0m] * (1 - fu) + table[v1, u1m] * fu
    return (top * (1 - fv) + bot * fv).astype(np.float32)
