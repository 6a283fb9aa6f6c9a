"""Physical, standard and paper constants: values skypoint takes from outside
(a standard, a reference program, the paper) rather than tunes. Each says its
source; the tunable defaults are in skypoint.defaults."""
from __future__ import annotations

import numpy as np

# --- the paper's experiments (section 5) ---------------------------------------

#: Number of sky elements of the paper's experiments.
PAPER_ELEMENTS: int = 471
#: Resolution (px) and frame count of the paper's animation experiment.
PAPER_RESOLUTION: tuple[int, int] = (512, 512)
PAPER_FRAMES: int = 30

# --- photometry and the sun ----------------------------------------------------

#: Luminous efficacy (lm/W) Radiance uses to read radiance as luminance.
RADIANCE_EFFICACY: float = 179.0
#: Solid angle (sr) of the sun's disk: pi * r^2 for its mean radius, 0.2666 deg.
SUN_SOLID_ANGLE_SR: float = 6.8e-5
#: CCT (K) of CIE standard illuminant D65 (CIE 015), the neutral white.
D65_CCT_K: float = 6504.0

# --- solar position (NREL SPA inputs when a sky file gives none) ---------------

#: Delta T = TT - UT (s): the IERS value for 2024-2026 (69.1-69.3 s).
DELTA_T_S: float = 69.2
#: Sea-level air pressure (mbar) of the ISO 2533 standard atmosphere.
STANDARD_PRESSURE_MBAR: float = 1013.25
#: Yearly mean air temperature (deg C) for refraction: pvlib's spa_python default.
STANDARD_TEMPERATURE_C: float = 12.0

# --- colour (one home each) -------------------------------------------------

#: Rec. 709 luminance weights of linear R, G, B (float64).
REC709_LUMA = np.array([0.2126, 0.7152, 0.0722])

#: IEC 61966-2-1: the linear segment's end (linear value) and slope.
SRGB_LINEAR_LIMIT = 0.0031308
SRGB_LINEAR_SLOPE = 12.92
#: IEC 61966-2-1: the power segment's offset a and exponent.
SRGB_OFFSET = 0.055
SRGB_GAMMA = 2.4
#: IEC 61966-2-1: the linear segment's end in encoded values.
SRGB_DECODE_LIMIT = 0.04045
