"""What the light engines return for a batch of surface points."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LodInputs:
    """Per-point inputs of the LOD rule (paper §3.3, §4.2).

    distance: (N,) float64 d_p, the nearest distance from the point to the viewer (m).
    footprint: (N,) float64 area of surface the point stands for (m^2).
    cos_view: (N,) float64 |cos| of the angle between the normal and the direction
        to the viewer at that nearest approach (M_p = footprint * cos_view).
    """

    distance: np.ndarray
    footprint: np.ndarray
    cos_view: np.ndarray


@dataclass(frozen=True)
class Illuminance:
    """Light arriving at N points.

    sky_lux: (N,) float64 illuminance from the sky, shadows included (lux).
    sun_lux: (N,) float64 direct sun illuminance, shadows included (lux).
    sky_rgb: (N, 3) float64 sky illuminance split by the elements' colours
        (RGB lux; its luminance equals sky_lux).
    elements_used: (N,) int32 j_p, the sky elements whose visibility was evaluated.
    """

    sky_lux: np.ndarray
    sun_lux: np.ndarray
    sky_rgb: np.ndarray
    elements_used: np.ndarray

    def __len__(self) -> int:
        return int(self.sky_lux.shape[0])
