"""The Sky: a CIE standard general (or uniform) sky with absolute scale, its
sun and colours. Immutable; built by `make_sky` or from a file (spec.py)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.sky import cie
from skypoint.sky.place import SunPlace
from skypoint.sky.quadrature import hemisphere_integrals
from skypoint.sky.types import Sun, direction_from_angles


@dataclass(frozen=True)
class Sky:
    """A sky luminance distribution L(direction) with an optional sun.

    type: CIE type 1-15 or "uniform".
    zenith_luminance: Lz, cd/m^2 (for "uniform", the luminance everywhere).
    horizontal_illuminance: unobstructed horizontal illuminance from the sky
        alone (no sun), lux = integral of L cos Z dw over the hemisphere.
    sun: the sun (direct_normal_illuminance 0 if below the horizon), or None
        when the sky file has no [sun].
    sky_colour: (3,) linear Rec.709 RGB with luminance 1.
    default_elements / default_epsilon: the file's [sampling], if any.
    source: the file it came from, if any.
    place: the SunPlace a sun given by time was computed for (latitude,
        longitude, grid convergence; skypoint.sky.place), else None. Not in the fingerprint
        (the sun's direction is).
    """

    type: int | str
    zenith_luminance: float
    horizontal_illuminance: float
    sun: Sun | None
    sky_colour: np.ndarray
    default_elements: int | None = None
    default_epsilon: float | None = None
    source: str | None = None
    place: SunPlace | None = None

    @property
    def _params(self) -> cie.CIEParameters:
        return cie.parameters(self.type)

    def relative_luminance(self, directions: np.ndarray) -> np.ndarray:
        """L/Lz (N,) for unit directions (N, 3); 0 below the horizon."""
        sun_dir = None if self.sun is None else self.sun.direction
        return cie.relative_luminance(directions, self._params, sun_dir)

    def luminance(self, directions: np.ndarray) -> np.ndarray:
        """Sky luminance (N,) cd/m^2 towards unit directions (N, 3); 0 below the horizon."""
        return self.zenith_luminance * self.relative_luminance(directions)

    def colour(self, directions: np.ndarray) -> np.ndarray:
        """(N, 3) linear RGB, luminance 1, of the sky towards directions (N, 3)."""
        n = np.asarray(directions).reshape(-1, 3).shape[0]
        return np.broadcast_to(self.sky_colour, (n, 3)).copy()

    @property
    def needs_sun(self) -> bool:
        """True when the luminance distribution is relative to the sun."""
        return self._params.sun_relative

    def fingerprint(self) -> str:
        """Stable hash (16 hex digits) of the physical content: type, scale,
        sun direction and DNI, colours. Sampling and source path are excluded."""
        def r(v: float) -> str:
            return f"{float(v):.12g}"
        content: dict = {"type": self.type, "zenith_luminance": r(self.zenith_luminance),
                         "sky_colour": [r(c) for c in self.sky_colour]}
        if self.sun is not None:
            content["sun"] = {"direction": [r(c) for c in self.sun.direction],
                              "dni": r(self.sun.direct_normal_illuminance),
                              "colour": [r(c) for c in self.sun.colour]}
        text = json.dumps(content, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def make_sun(altitude_deg: float, azimuth_deg: float, direct_normal_illuminance: float,
             colour: np.ndarray | None = None) -> Sun:
    """A Sun from its apparent altitude/azimuth (deg); below the horizon it gives no light."""
    from skypoint.sky.colour import default_sun_colour, normalise

    direction = direction_from_angles(np.radians(90.0 - altitude_deg), np.radians(azimuth_deg))
    dni = float(direct_normal_illuminance) if altitude_deg > 0.0 else 0.0
    rgb = default_sun_colour(altitude_deg) if colour is None else normalise(colour)
    return Sun(direction=direction, altitude_deg=float(altitude_deg),
               azimuth_deg=float(azimuth_deg) % 360.0, direct_normal_illuminance=dni, colour=rgb)


def relative_horizontal_integral(sky_type: int | str, sun_direction: np.ndarray | None) -> float:
    """Integral of (L/Lz) cos Z dw over the hemisphere (sr): Dv / Lz."""
    p = cie.parameters(sky_type)
    integral = hemisphere_integrals(lambda d: cie.relative_luminance(d, p, sun_direction),
                                    sun_direction, defaults.SKY.hemisphere_gauss_nodes)
    return float(integral.vector[0, 2])


def make_sky(sky_type: int | str, *, zenith_luminance: float | None = None,
             horizontal_illuminance: float | None = None, sun: Sun | None = None,
             colour: np.ndarray | None = None, default_elements: int | None = None,
             default_epsilon: float | None = None, source: str | None = None,
             place: SunPlace | None = None) -> Sky:
    """A Sky scaled by exactly one of zenith_luminance (cd/m^2) or
    horizontal_illuminance (lux). ValueError on inconsistent arguments
    (the file reader turns its own checks into InputError first)."""
    from skypoint.sky.colour import default_sky_colour, normalise

    params = cie.parameters(sky_type)
    if (zenith_luminance is None) == (horizontal_illuminance is None):
        raise ValueError("give exactly one of zenith_luminance or horizontal_illuminance")
    if params.sun_relative and (sun is None or sun.altitude_deg < 0.0):
        raise ValueError(f"CIE sky type {sky_type} is relative to the sun and needs it above the horizon")
    ratio = relative_horizontal_integral(sky_type, None if sun is None else sun.direction)
    if zenith_luminance is not None:
        lz, dv = float(zenith_luminance), float(zenith_luminance) * ratio
    else:
        lz, dv = float(horizontal_illuminance) / ratio, float(horizontal_illuminance)
    rgb = default_sky_colour(sky_type) if colour is None else normalise(colour)
    return Sky(type=sky_type, zenith_luminance=lz, horizontal_illuminance=dv, sun=sun,
               sky_colour=rgb, default_elements=default_elements,
               default_epsilon=default_epsilon, source=source, place=place)
