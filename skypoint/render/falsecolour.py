"""False-colour illuminance images, read the way daylight analysts read
Radiance's `falsecolor`: a colour scale in lux with a legend, optional log
scale and contour lines at the legend steps.

Works on a lux image (h, w) float; pixels without geometry are NaN and shown
as black.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Palette stops (value in 0..1 -> linear-ish display RGB), close to Radiance's
# default falsecolor scale: deep purple, blue, cyan, green, yellow, orange, red.
_STOPS = np.array([0.0, 0.16, 0.33, 0.5, 0.66, 0.83, 1.0])
_COLOURS = np.array([[0.18, 0.00, 0.33], [0.10, 0.10, 0.85], [0.00, 0.65, 0.85], [0.15, 0.75, 0.20],
                     [0.90, 0.90, 0.10], [1.00, 0.55, 0.00], [0.85, 0.00, 0.00]])

LEGEND_WIDTH = 96


@dataclass(frozen=True)
class FalseColourScale:
    """maximum: lux at the top of the scale; steps: legend divisions;
    log_decades: 0 for a linear scale, else the decades below maximum shown."""

    maximum: float
    steps: int = 10
    log_decades: float = 0.0

    def normalise(self, lux: np.ndarray) -> np.ndarray:
        """lux -> position 0..1 on the scale."""
        lux = np.asarray(lux, np.float64)
        if self.log_decades > 0:
            lo = self.maximum / 10.0**self.log_decades
            v = np.log10(np.maximum(lux, lo) / lo) / self.log_decades
        else:
            v = lux / self.maximum
        return np.clip(v, 0.0, 1.0)

    def value_at(self, t: np.ndarray) -> np.ndarray:
        """position 0..1 -> lux (inverse of normalise)."""
        t = np.asarray(t, np.float64)
        if self.log_decades > 0:
            return self.maximum / 10.0**self.log_decades * 10.0 ** (t * self.log_decades)
        return t * self.maximum


def nice_maximum(lux: np.ndarray) -> float:
    """A round number (1, 1.5, 2, 3, 4, 5, 6 or 8 x 10^k) at or above the 99th percentile of the finite lux."""
    finite = np.asarray(lux)[np.isfinite(lux)]
    top = float(np.percentile(finite, 99)) if finite.size else 1.0
    top = max(top, 1e-3)
    k = 10.0 ** np.floor(np.log10(top))
    return float(next(m * k for m in (1, 1.5, 2, 3, 4, 5, 6, 8, 10) if m * k >= top))


def palette(t: np.ndarray) -> np.ndarray:
    """Scale position (...,) in 0..1 -> RGB (..., 3) in 0..1."""
    t = np.clip(np.asarray(t, np.float64), 0, 1)
    return np.stack([np.interp(t, _STOPS, _COLOURS[:, c]) for c in range(3)], axis=-1)


def falsecolour_image(lux: np.ndarray, scale: FalseColourScale | None = None, contours: bool = False,
                      legend: bool = True, unit: str = "lux") -> np.ndarray:
    """Lux image (h, w) -> uint8 RGB image (h, w [+ legend], 3)."""
    lux = np.asarray(lux, np.float64)
    scale = scale or FalseColourScale(nice_maximum(lux))
    t = scale.normalise(np.nan_to_num(lux, nan=0.0))
    if contours:
        # bands of equal legend step: a contour where a pixel's band differs from its right/lower neighbour
        band = np.minimum((t * scale.steps).astype(int), scale.steps - 1)
        edge = np.zeros_like(band, bool)
        edge[:, :-1] |= band[:, :-1] != band[:, 1:]
        edge[:-1, :] |= band[:-1, :] != band[1:, :]
        rgb = np.zeros(lux.shape + (3,))
        rgb[edge] = palette(t[edge])
    else:
        rgb = palette(t)
    rgb[~np.isfinite(lux)] = 0.0
    img = np.round(rgb * 255).astype(np.uint8)
    return np.concatenate([img, legend_strip(scale, lux.shape[0], unit)], axis=1) if legend else img


def legend_strip(scale: FalseColourScale, height: int, unit: str = "lux") -> np.ndarray:
    """A (height, LEGEND_WIDTH, 3) uint8 legend: colour blocks for each step and their values, `unit` on top."""
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (LEGEND_WIDTH, height), (0, 0, 0))
    draw = ImageDraw.Draw(img)
    top, bottom = 14, height - 4
    step_h = (bottom - top) / scale.steps
    for s in range(scale.steps):
        y0 = bottom - (s + 1) * step_h
        colour = tuple(int(round(255 * c)) for c in palette((s + 0.5) / scale.steps))
        draw.rectangle([2, y0, 26, y0 + step_h], fill=colour)
        draw.text((30, y0), _fmt(scale.value_at((s + 1) / scale.steps)), fill=(255, 255, 255))
    draw.text((2, 1), unit, fill=(255, 255, 255))
    return np.asarray(img, np.uint8)


def _fmt(v: float) -> str:
    return f"{v:,.0f}" if v >= 10 else f"{v:.2g}"
