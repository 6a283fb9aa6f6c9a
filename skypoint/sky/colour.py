"""Sky and sun chromaticity as linear Rec.709 RGB with luminance 1.

Luminance 1 (Rec.709 Y = 0.2126 R + 0.7152 G + 0.0722 B = 1) means that lux
times colour is RGB lux: the colour changes hue, never brightness. Defaults
come from colour temperatures: the CIE daylight locus for the sky (bluish when
clear, near D65 when overcast), the Planckian locus for the sun (warmer when low).
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.constants import REC709_LUMA

#: CIE XYZ -> linear Rec.709 RGB (D65 white), IEC 61966-2-1.
XYZ_TO_REC709 = np.array([
    [3.2404542, -1.5371385, -0.4985314],
    [-0.9692660, 1.8760108, 0.0415560],
    [0.0556434, -0.2040259, 1.0572252],
])


def luminance_of(rgb: np.ndarray) -> np.ndarray:
    """Rec.709 Y of linear RGB (..., 3) -> (...)."""
    return np.asarray(rgb, dtype=np.float64) @ REC709_LUMA


def normalise(rgb: np.ndarray) -> np.ndarray:
    """Scale linear RGB (3,) to Rec.709 Y = 1; ValueError if it has no luminance."""
    rgb = np.asarray(rgb, dtype=np.float64)
    y = float(luminance_of(rgb))
    if not np.isfinite(y) or y <= 0.0:
        raise ValueError("a colour needs a positive luminance")
    return rgb / y


def xy_to_rgb(x: float, y: float) -> np.ndarray:
    """Linear Rec.709 RGB (3,) of chromaticity (x, y) with Y = 1, out-of-gamut
    negatives clipped (then renormalised)."""
    xyz = np.array([x / y, 1.0, (1.0 - x - y) / y])
    return normalise(np.maximum(XYZ_TO_REC709 @ xyz, 0.0))


def daylight_xy(cct: float) -> tuple[float, float]:
    """CIE daylight locus (CIE 15:2004 eq. 3.3-3.4), valid 4000-25000 K."""
    t = float(np.clip(cct, 4000.0, 25000.0))
    if t <= 7000.0:
        x = -4.6070e9 / t**3 + 2.9678e6 / t**2 + 0.09911e3 / t + 0.244063
    else:
        x = -2.0064e9 / t**3 + 1.9018e6 / t**2 + 0.24748e3 / t + 0.237040
    return x, -3.000 * x * x + 2.870 * x - 0.275


def planckian_xy(cct: float) -> tuple[float, float]:
    """Planckian locus, Kim et al. (2002) cubic spline, valid 1667-25000 K."""
    t = float(np.clip(cct, 1667.0, 25000.0))
    if t <= 4000.0:
        x = -0.2661239e9 / t**3 - 0.2343589e6 / t**2 + 0.8776956e3 / t + 0.179910
    else:
        x = -3.0258469e9 / t**3 + 2.1070379e6 / t**2 + 0.2226347e3 / t + 0.240390
    if t <= 2222.0:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif t <= 4000.0:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    return x, y


def default_sky_colour(sky_type: int | str) -> np.ndarray:
    """(3,) sky colour by CIE type group: overcast 1-6, intermediate 7-10, clear 11-15."""
    if sky_type == "uniform":
        cct = defaults.SKY.cct_uniform_k
    elif sky_type <= 6:
        cct = defaults.SKY.cct_overcast_k
    elif sky_type <= 10:
        cct = defaults.SKY.cct_intermediate_k
    else:
        cct = defaults.SKY.cct_clear_k
    return xy_to_rgb(*daylight_xy(cct))


def sun_cct(altitude_deg: float) -> float:
    """Correlated colour temperature (K) of direct sunlight at an altitude."""
    alt = max(float(altitude_deg), 0.0)
    lo, hi = defaults.SUN.cct_horizon_k, defaults.SUN.cct_high_k
    return hi - (hi - lo) * float(np.exp(-alt / defaults.SUN.cct_altitude_scale_deg))


def default_sun_colour(altitude_deg: float) -> np.ndarray:
    """(3,) sun colour: orange near the horizon, near white high in the sky."""
    return xy_to_rgb(*planckian_xy(sun_cct(altitude_deg)))
