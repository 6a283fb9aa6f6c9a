"""Constants of the standards skypoint follows (one home each).

REC709_LUMA: Rec. 709 luminance weights of linear R, G, B; a colour of
luminance 1 (REC709_LUMA . rgb = 1) times lux is RGB lux.
SRGB_*: the IEC 61966-2-1 sRGB transfer curve, encoded = 12.92 c below
SRGB_LINEAR_LIMIT, else (1 + SRGB_OFFSET) c^(1 / SRGB_GAMMA) - SRGB_OFFSET
(decoding switches at SRGB_DECODE_LIMIT, the same point encoded).
"""
from __future__ import annotations

import numpy as np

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
