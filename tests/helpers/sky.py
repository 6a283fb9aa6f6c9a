"""The CIE sky's reference: ISO 15469 written out with math only, and its
hemisphere integral by scipy quadrature (an independent integrator)."""
from __future__ import annotations

import math

from scipy import integrate

from skypoint.sky.cie import CIE_TYPES

SUN_ALT, SUN_AZ = 35.0, 160.0


def scalar_relative(t: int, z: float, a: float, zs: float, az_s: float) -> float:
    """L/Lz written out from ISO 15469 with math only: the reference."""
    p = CIE_TYPES[t]
    phi = 1.0 + p.a * math.exp(p.b / math.cos(z)) if z < math.pi / 2 else 1.0
    phi0 = 1.0 + p.a * math.exp(p.b)
    cos_chi = math.cos(zs) * math.cos(z) + math.sin(zs) * math.sin(z) * math.cos(a - az_s)
    chi = math.acos(max(-1.0, min(1.0, cos_chi)))
    f = 1 + p.c * (math.exp(p.d * chi) - math.exp(p.d * math.pi / 2)) + p.e * cos_chi**2
    fz = 1 + p.c * (math.exp(p.d * zs) - math.exp(p.d * math.pi / 2)) + p.e * math.cos(zs) ** 2
    return f * phi / (fz * phi0)


def scipy_horizontal(t: int, zs: float, az_s: float) -> float:
    """integral of (L/Lz) cos Z sin Z dZ dA, with breakpoints at the sun's cusp."""
    def f(z, a):
        return scalar_relative(t, z, a, zs, az_s) * math.cos(z) * math.sin(z)
    value, _ = integrate.nquad(f, [[0.0, math.pi / 2], [0.0, 2 * math.pi]],
                               opts=[{"points": [zs], "epsrel": 1e-10, "limit": 200},
                                     {"points": [az_s], "epsrel": 1e-10, "limit": 200}])
    return value


def sun_needs_a_place(sky_file) -> bool:
    """Whether a sky file gives the sun's time without latitude/longitude (the place comes from a scene's CRS)."""
    import tomllib
    from pathlib import Path

    sun = tomllib.loads(Path(sky_file).read_text()).get("sun", {})
    return "time" in sun and "latitude" not in sun
