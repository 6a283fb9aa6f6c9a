"""Solar position (NREL SPA) against published reference values, and the sun
a sky file gives."""
from __future__ import annotations

from datetime import datetime, timedelta, timezone

import numpy as np
import pytest

from skypoint.sky import sky_from_dict
from skypoint.sky.sun_position import julian_day, solar_position
from tolerances import SOLAR_POSITION_TOL_DEG

from tolerances import F64_ABS, JULIAN_DAY_ABS


def test_spa_paper_example():
    """Reda & Andreas (2004) table A5.1: topocentric zenith (with refraction)
    50.11162 deg and azimuth 194.34024 deg."""
    when = datetime.fromisoformat("2003-10-17T12:30:30-07:00")
    pos = solar_position(when, 39.742476, -105.1786, elevation=1830.14, pressure=820.0,
                         temperature=11.0, delta_t=67.0)
    assert abs(pos.zenith - 50.11162) <= SOLAR_POSITION_TOL_DEG / 100
    assert abs(pos.azimuth - 194.34024) <= SOLAR_POSITION_TOL_DEG / 100


def test_julian_day_of_published_epochs():
    """Meeus, Astronomical Algorithms ch. 7: J2000.0 and 1957 Oct 4.81 (Sputnik)."""
    assert julian_day(datetime(2000, 1, 1, 12, tzinfo=timezone.utc)) == 2451545.0
    sputnik = datetime(1957, 10, 4, tzinfo=timezone.utc) + timedelta(days=0.81)
    assert julian_day(sputnik) == pytest.approx(2436116.31, abs=JULIAN_DAY_ABS)


def test_same_instant_in_two_offsets_is_the_same_sun():
    a = solar_position(datetime.fromisoformat("2024-06-21T12:00:00+09:00"), 35.68, 139.77)
    b = solar_position(datetime.fromisoformat("2024-06-21T03:00:00+00:00"), 35.68, 139.77)
    assert (a.zenith, a.azimuth) == (b.zenith, b.azimuth)


def test_equinox_noon_at_the_equator_is_overhead():
    """2024 March equinox 03:06 UT; at the subsolar longitude the sun is within
    the equation of time's and declination's drift of the zenith (< 0.1 deg)."""
    when = datetime(2024, 3, 20, 3, 6, tzinfo=timezone.utc)
    # subsolar longitude: solar noon where the hour angle is 0 (equation of time -7.5 min)
    lon = -(3 + 6 / 60 - 12 - 7.5 / 60) * 15
    pos = solar_position(when, 0.0, lon, pressure=0.0)
    assert pos.zenith < 0.1


def test_sky_file_location_and_time_gives_the_spa_sun():
    data = {"sky": {"type": 12, "horizontal_illuminance": 10000.0},
            "sun": {"latitude": 39.742476, "longitude": -105.1786, "time": "2003-10-17T12:30:30-07:00",
                    "elevation": 1830.14, "pressure": 820.0, "temperature": 11.0, "delta_t": 67.0,
                    "direct_normal_illuminance": 80000.0}}
    sky = sky_from_dict(data)
    assert 90 - sky.sun.altitude_deg == pytest.approx(50.11162, abs=SOLAR_POSITION_TOL_DEG / 100)
    assert sky.sun.azimuth_deg == pytest.approx(194.34024, abs=SOLAR_POSITION_TOL_DEG / 100)
    z = np.radians(90 - sky.sun.altitude_deg)
    a = np.radians(sky.sun.azimuth_deg)
    np.testing.assert_allclose(sky.sun.direction, [np.sin(z) * np.sin(a), np.sin(z) * np.cos(a), np.cos(z)],
                               atol=F64_ABS)
    assert sky.sun.direct_normal_illuminance == 80000.0


def test_night_sun_gives_no_direct_light_for_an_overcast_sky():
    data = {"sky": {"type": 1, "zenith_luminance": 100.0},
            "sun": {"latitude": 51.5, "longitude": 0.0, "time": "2024-12-21T00:00:00Z",
                    "direct_normal_illuminance": 50000.0}}
    sky = sky_from_dict(data)
    assert sky.sun.altitude_deg < -50
    assert sky.sun.direct_normal_illuminance == 0.0


def test_sun_given_below_the_horizon_has_no_direct_light():
    sky = sky_from_dict({"sky": {"type": 5, "zenith_luminance": 100.0},
                         "sun": {"altitude": -3.0, "azimuth": 270.0, "direct_normal_illuminance": 1000.0}})
    assert sky.sun.direct_normal_illuminance == 0.0
    assert sky.sun.direction[2] < 0
