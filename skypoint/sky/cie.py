"""CIE Standard General Sky (ISO 15469:2004 / CIE S 011/E:2003): relative
luminance L/Lz of the 15 sky types, and the uniform sky.

With Z the zenith angle of a sky point, Zs the sun's and chi the angle between
them:  L/Lz = f(chi)*phi(Z) / (f(Zs)*phi(0)),
phi(Z) = 1 + a*exp(b/cos Z)  (1 at the horizon),
f(chi) = 1 + c*(exp(d*chi) - exp(d*pi/2)) + e*cos^2(chi).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CIEParameters:
    """The five coefficients of one CIE standard general sky type."""

    a: float
    b: float
    c: float
    d: float
    e: float

    @property
    def sun_relative(self) -> bool:
        """True when the distribution depends on the sun (types other than 1, 3, 5)."""
        return self.c != 0.0 or self.e != 0.0


#: ISO 15469 table 1 (the same as DESIGN.md's table).
CIE_TYPES: dict[int, CIEParameters] = {
    1: CIEParameters(4.0, -0.70, 0, -1.0, 0.00),
    2: CIEParameters(4.0, -0.70, 2, -1.5, 0.15),
    3: CIEParameters(1.1, -0.80, 0, -1.0, 0.00),
    4: CIEParameters(1.1, -0.80, 2, -1.5, 0.15),
    5: CIEParameters(0.0, -1.00, 0, -1.0, 0.00),
    6: CIEParameters(0.0, -1.00, 2, -1.5, 0.15),
    7: CIEParameters(0.0, -1.00, 5, -2.5, 0.30),
    8: CIEParameters(0.0, -1.00, 10, -3.0, 0.45),
    9: CIEParameters(-1.0, -0.55, 2, -1.5, 0.15),
    10: CIEParameters(-1.0, -0.55, 5, -2.5, 0.30),
    11: CIEParameters(-1.0, -0.55, 10, -3.0, 0.45),
    12: CIEParameters(-1.0, -0.32, 10, -3.0, 0.45),
    13: CIEParameters(-1.0, -0.32, 16, -3.0, 0.30),
    14: CIEParameters(-1.0, -0.15, 16, -3.0, 0.30),
    15: CIEParameters(-1.0, -0.15, 24, -2.8, 0.15),
}

#: The uniform sky as CIE-shaped parameters: phi = 1 and f = 1 everywhere.
UNIFORM = CIEParameters(0.0, -1.0, 0.0, -1.0, 0.0)


def parameters(sky_type: int | str) -> CIEParameters:
    """Coefficients of CIE type 1-15 or "uniform"; KeyError otherwise."""
    return UNIFORM if sky_type == "uniform" else CIE_TYPES[sky_type]


def gradation(cos_z: np.ndarray, p: CIEParameters) -> np.ndarray:
    """phi(Z) for cos Z >= 0 (N,); exactly 1 at the horizon (cos Z = 0)."""
    cos_z = np.asarray(cos_z, dtype=np.float64)
    safe = np.where(cos_z > 0.0, cos_z, 1.0)
    return np.where(cos_z > 0.0, 1.0 + p.a * np.exp(p.b / safe), 1.0)


def indicatrix(cos_chi: np.ndarray, p: CIEParameters) -> np.ndarray:
    """f(chi) from cos(chi) (N,): the scattering indicatrix around the sun."""
    cos_chi = np.clip(np.asarray(cos_chi, dtype=np.float64), -1.0, 1.0)
    chi = np.arccos(cos_chi)
    return 1.0 + p.c * (np.exp(p.d * chi) - np.exp(p.d * np.pi / 2)) + p.e * cos_chi**2


def relative_luminance(directions: np.ndarray, p: CIEParameters,
                       sun_direction: np.ndarray | None) -> np.ndarray:
    """L/Lz (N,) for unit directions (N, 3); 0 below the horizon (z < 0).

    sun_direction (3,) may be None only for a sky that is not sun-relative.
    """
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    cos_z = d[:, 2]
    value = gradation(cos_z, p) / gradation(np.array(1.0), p)
    if p.sun_relative:
        if sun_direction is None:
            raise ValueError("this CIE sky type needs the sun's direction")
        s = np.asarray(sun_direction, dtype=np.float64)
        value = value * indicatrix(d @ s, p) / indicatrix(np.array(s[2]), p)
    return np.where(cos_z >= 0.0, value, 0.0)
