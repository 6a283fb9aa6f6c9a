"""Plain data shared by the sky model and the light engines.

Conventions (DESIGN.md): z up, azimuth clockwise from north (+y), east = +x.
A direction (x, y, z) towards the sky has zenith angle Z = acos(z) and
azimuth A = atan2(x, y) in [0, 2*pi).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def direction_from_angles(zenith: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) towards the sky from zenith and azimuth (radians)."""
    zenith = np.asarray(zenith, dtype=np.float64)
    azimuth = np.asarray(azimuth, dtype=np.float64)
    s = np.sin(zenith)
    return np.stack([s * np.sin(azimuth), s * np.cos(azimuth), np.cos(zenith)], axis=-1)


def angles_from_direction(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(zenith, azimuth) in radians of unit vectors (..., 3); azimuth in [0, 2*pi)."""
    d = np.asarray(d, dtype=np.float64)
    zenith = np.arccos(np.clip(d[..., 2], -1.0, 1.0))
    azimuth = np.mod(np.arctan2(d[..., 0], d[..., 1]), 2 * np.pi)
    return zenith, azimuth


@dataclass(frozen=True)
class Sun:
    """The sun as a directional light.

    direction: (3,) float64 unit vector towards the sun.
    altitude_deg, azimuth_deg: the same direction in degrees (azimuth clockwise from north).
    direct_normal_illuminance: lux on a surface facing the sun (0 when it is below the horizon).
    colour: (3,) float64 linear RGB with luminance (Rec.709 Y) 1, so lux * colour is RGB lux.
    """

    direction: np.ndarray
    altitude_deg: float
    azimuth_deg: float
    direct_normal_illuminance: float
    colour: np.ndarray = field(default_factory=lambda: np.ones(3))


@dataclass(frozen=True)
class SkyElements:
    """The sky hemisphere cut into n elements, each one directional light (paper §3.1).

    directions: (n, 3) float64 representative unit direction of each element
        (luminance-weighted, not just the cell centre).
    solid_angle: (n,) float64 sr; sums to 2*pi.
    luminance: (n,) float64 mean luminance over the element, cd/m^2.
    bounds: (n, 4) float64 [zenith_min, zenith_max, azimuth_min, azimuth_max] in
        radians; azimuth_max may exceed 2*pi for a cell that wraps past north.
    colour: (n, 3) float64 linear RGB with luminance 1.
    epsilon: the energy threshold the split used (cd/m^2 * sr), or nan for fixed splits.
    method: "adaptive", "tregenza", "reinhart:N" ...
    mean_luminance: (n,) float64 plain mean of L over the element (cd/m^2), or
        None. `luminance` may differ from it by the element's cosine spread when
        the split stores the illuminance-vector luminance (see sky/elements.py).
    """

    directions: np.ndarray
    solid_angle: np.ndarray
    luminance: np.ndarray
    bounds: np.ndarray
    colour: np.ndarray
    epsilon: float = float("nan")
    method: str = "adaptive"
    mean_luminance: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.solid_angle.shape[0])

    @property
    def energy(self) -> np.ndarray:
        """(n,) L * dω of each element (cd/m^2 * sr = lux on a surface facing it)."""
        return self.luminance * self.solid_angle

    def unshadowed_lux(self, normals: np.ndarray) -> np.ndarray:
        """(N, n) E_i = L_i * ω_i * max(0, n·d_i) for unit normals (N, 3): each
        element's contribution with no obstruction, the quantity LOD sorts by."""
        cos = np.asarray(normals, dtype=np.float64) @ self.directions.T
        return np.maximum(cos, 0.0) * self.energy[None, :]

    def sample_directions(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Directions inside each element, uniform in solid angle.

        u, v: arrays broadcastable to (..., n) in [0, 1); returns (..., n, 3).
        Used to sample visibility over an element's area rather than at one
        direction (one direction per element errs badly in narrow openings).
        """
        zmin, zmax, amin, amax = (self.bounds[:, k] for k in range(4))
        cmin, cmax = np.cos(zmax), np.cos(zmin)
        cz = cmin + np.asarray(u) * (cmax - cmin)
        az = amin + np.asarray(v) * (amax - amin)
        return direction_from_angles(np.arccos(np.clip(cz, -1, 1)), az)
