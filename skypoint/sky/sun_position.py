"""Solar position by NREL's Solar Position Algorithm (Reda & Andreas 2004,
NREL/TP-560-34302; +-0.0003 deg for years -2000..6000).

What is computed: the *topocentric* (observer on the Earth's surface, parallax
included) *apparent* position, i.e. with atmospheric refraction for the given
pressure and temperature, as SPA's published example. Azimuth is clockwise
from north (skypoint's convention, the same as SPA's "azimuth").
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone

import numpy as np

from skypoint import constants
from skypoint.sky.spa_terms import B_TERMS, L_TERMS, NUTATION, R_TERMS


@dataclass(frozen=True)
class SolarPosition:
    """Topocentric apparent solar position in degrees."""

    zenith: float
    azimuth: float

    @property
    def altitude(self) -> float:
        return 90.0 - self.zenith


def julian_day(when: datetime) -> float:
    """Julian day (UT) of an aware datetime."""
    if when.tzinfo is None or when.utcoffset() is None:
        raise ValueError("the time needs a UTC offset")
    utc = when.astimezone(timezone.utc)
    j2000 = datetime(2000, 1, 1, 12, tzinfo=timezone.utc)
    return 2451545.0 + (utc - j2000).total_seconds() / 86400.0


def _series(terms: list[np.ndarray], jme: float) -> float:
    """sum_i jme^i * sum_rows A cos(B + C jme), / 1e8 (radians or AU)."""
    total = 0.0
    for power, t in enumerate(terms):
        total += float(np.sum(t[:, 0] * np.cos(t[:, 1] + t[:, 2] * jme))) * jme**power
    return total / 1e8


def _nutation(jce: float) -> tuple[float, float]:
    """Nutation in longitude and obliquity (deg)."""
    x = np.array([
        297.85036 + 445267.111480 * jce - 0.0019142 * jce**2 + jce**3 / 189474.0,
        357.52772 + 35999.050340 * jce - 0.0001603 * jce**2 - jce**3 / 300000.0,
        134.96298 + 477198.867398 * jce + 0.0086972 * jce**2 + jce**3 / 56250.0,
        93.27191 + 483202.017538 * jce - 0.0036825 * jce**2 + jce**3 / 327270.0,
        125.04452 - 1934.136261 * jce + 0.0020708 * jce**2 + jce**3 / 450000.0,
    ])
    arg = np.radians(NUTATION[:, :5] @ x)
    a, b, c, d = NUTATION[:, 5], NUTATION[:, 6], NUTATION[:, 7], NUTATION[:, 8]
    dpsi = float(np.sum((a + b * jce) * np.sin(arg))) / 36e6
    deps = float(np.sum((c + d * jce) * np.cos(arg))) / 36e6
    return dpsi, deps


def _obliquity(jme: float) -> float:
    """Mean obliquity of the ecliptic (arcsec), Laskar's polynomial."""
    u = jme / 10.0
    coef = [84381.448, -4680.93, -1.55, 1999.25, -51.38, -249.67, -39.05, 7.12, 27.87, 5.79, 2.45]
    return sum(c * u**k for k, c in enumerate(coef))


def _refraction(e0: float, pressure: float, temperature: float) -> float:
    """Refraction (deg) at true elevation e0 (deg), SPA eq. 42; none well below the horizon."""
    if e0 < -(0.26667 + 0.5667):
        return 0.0
    return (pressure / 1010.0) * (283.0 / (273.0 + temperature)) * 1.02 / (
        60.0 * np.tan(np.radians(e0 + 10.3 / (e0 + 5.11))))


def solar_position(when: datetime, latitude: float, longitude: float, elevation: float = 0.0,
                   pressure: float = constants.STANDARD_PRESSURE_MBAR,
                   temperature: float = constants.STANDARD_TEMPERATURE_C,
                   delta_t: float = constants.DELTA_T_S) -> SolarPosition:
    """Sun position for an aware datetime at latitude/longitude (deg, east +),
    elevation (m), pressure (mbar), temperature (deg C), delta_t = TT - UT (s)."""
    jd = julian_day(when)
    jde = jd + delta_t / 86400.0
    jc, jce = (jd - 2451545.0) / 36525.0, (jde - 2451545.0) / 36525.0
    jme = jce / 10.0

    lon_helio = np.degrees(_series(L_TERMS, jme)) % 360.0
    lat_helio = np.degrees(_series(B_TERMS, jme))
    radius = _series(R_TERMS, jme)
    theta = (lon_helio + 180.0) % 360.0
    beta = -lat_helio

    dpsi, deps = _nutation(jce)
    eps = np.radians(_obliquity(jme) / 3600.0 + deps)
    lam = np.radians(theta + dpsi - 20.4898 / (3600.0 * radius))
    beta_r = np.radians(beta)

    nu0 = (280.46061837 + 360.98564736629 * (jd - 2451545.0)
           + 0.000387933 * jc**2 - jc**3 / 38710000.0) % 360.0
    nu = nu0 + dpsi * np.cos(eps)
    alpha = np.degrees(np.arctan2(np.sin(lam) * np.cos(eps) - np.tan(beta_r) * np.sin(eps),
                                  np.cos(lam))) % 360.0
    delta = np.arcsin(np.sin(beta_r) * np.cos(eps) + np.cos(beta_r) * np.sin(eps) * np.sin(lam))
    hour = np.radians((nu + longitude - alpha) % 360.0)

    # Topocentric correction (parallax of the observer on the Earth's surface).
    xi = np.radians(8.794 / (3600.0 * radius))
    phi = np.radians(latitude)
    u = np.arctan(0.99664719 * np.tan(phi))
    x = np.cos(u) + elevation / 6378140.0 * np.cos(phi)
    y = 0.99664719 * np.sin(u) + elevation / 6378140.0 * np.sin(phi)
    denom = np.cos(delta) - x * np.sin(xi) * np.cos(hour)
    dalpha = np.arctan2(-x * np.sin(xi) * np.sin(hour), denom)
    delta_t_ = np.arctan2((np.sin(delta) - y * np.sin(xi)) * np.cos(dalpha), denom)
    hour_t = hour - dalpha

    e0 = np.degrees(np.arcsin(np.sin(phi) * np.sin(delta_t_)
                              + np.cos(phi) * np.cos(delta_t_) * np.cos(hour_t)))
    e = e0 + _refraction(e0, pressure, temperature)
    gamma = np.degrees(np.arctan2(np.sin(hour_t),
                                  np.cos(hour_t) * np.sin(phi) - np.tan(delta_t_) * np.cos(phi)))
    return SolarPosition(zenith=float(90.0 - e), azimuth=float((gamma + 180.0) % 360.0))
