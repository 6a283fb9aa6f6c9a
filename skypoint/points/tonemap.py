"""One exposure rule for the whole path, shared by `export`, `play` and `render`,
so a point frame and a direct render of the same frame compare pixel for pixel.

Linear pixel value = albedo * (E_sky_rgb + E_sun * sun colour) / pi, i.e.
luminance in cd/m^2 of a Lambertian surface. The auto exposure maps the
luminance of a white, unshadowed horizontal surface, (E_sky_h + E_sun_h)/pi,
to display value WHITE_POINT before the tone curve; `stops` shifts it.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.constants import SRGB_GAMMA, SRGB_LINEAR_LIMIT, SRGB_LINEAR_SLOPE, SRGB_OFFSET

#: Display value a white unshadowed horizontal surface reaches (before sRGB).
WHITE_POINT = defaults.TONEMAP.white_point


def auto_exposure(horizontal_sky_lux: float, sun_dni: float, sun_altitude_deg: float, stops: float = 0.0) -> float:
    """Scale k (1 / (cd/m^2)) with display = curve(k * L)."""
    sun_h = max(0.0, sun_dni * np.sin(np.radians(sun_altitude_deg)))
    white = max((horizontal_sky_lux + sun_h) / np.pi, 1e-6)
    return float(WHITE_POINT / white * 2.0**stops)


def exposure_for_sky(sky, stops: float = 0.0) -> float:
    """auto_exposure for a skypoint.sky.Sky."""
    sun = sky.sun
    dni = sun.direct_normal_illuminance if sun is not None else 0.0
    alt = sun.altitude_deg if sun is not None else 0.0
    return auto_exposure(sky.horizontal_illuminance, dni, alt, stops)


def tone_map(linear: np.ndarray, k: float) -> np.ndarray:
    """Linear cd/m^2 (..., 3) -> display-linear [0, 1]: a plain clamp of k*L.

    A clamp (not a filmic curve) keeps the map linear below white, so mean 8-bit
    differences between two renders stay proportional to lux differences."""
    return np.clip(np.asarray(linear, np.float32) * np.float32(k), 0.0, 1.0)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding of display-linear values in [0, 1]."""
    c = np.clip(np.asarray(c, np.float32), 0.0, 1.0)
    return np.where(c <= SRGB_LINEAR_LIMIT, SRGB_LINEAR_SLOPE * c,
                    (1 + SRGB_OFFSET) * np.power(c, 1 / SRGB_GAMMA) - SRGB_OFFSET)


def to_8bit(linear: np.ndarray, k: float) -> np.ndarray:
    """Linear cd/m^2 (h, w, 3) -> sRGB uint8 (h, w, 3)."""
    return np.round(linear_to_srgb(tone_map(linear, k)) * 255.0).astype(np.uint8)
