"""skypoint.sky.clock: instants need a zone, steps are positive, ranges run forwards, local days in UTC."""
from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from skypoint.errors import InputError
from skypoint.sky import clock
from skypoint.sky.sun_position import solar_position
from tolerances import F64_ABS, F64_TRANSFORM_ABS


def test_an_instant_needs_a_zone():
    with pytest.raises(InputError, match="no time zone"):
        clock.parse_instant("2026-03-21T12:00")
    assert clock.parse_instant("2026-03-21T12:00Z") == dt.datetime(2026, 3, 21, 12, tzinfo=dt.timezone.utc)
    when = clock.parse_instant("2026-03-21T13:00+01:00")
    assert when.astimezone(dt.timezone.utc).hour == 12
    assert clock.parse_instant("2026-03-21T12:00", zone=clock.parse_zone("Europe/Amsterdam")).utcoffset() == \
        dt.timedelta(hours=1)
    with pytest.raises(InputError, match="ISO 8601"):
        clock.parse_instant("noon")


def test_steps_must_be_positive():
    assert clock.parse_step("15min") == dt.timedelta(minutes=15)
    assert clock.parse_step("1h") == dt.timedelta(hours=1)
    assert clock.parse_step("30s") == dt.timedelta(seconds=30)
    for bad, why in (("0min", "zero"), ("0", "not a step"), ("-5min", "not a step"), ("5 parsecs", "not a step")):
        with pytest.raises(InputError, match=why):
            clock.parse_step(bad)


def test_a_range_runs_forwards_and_steps_include_its_end():
    a, b = clock.parse_range("2026-03-21T09:00+01:00/2026-03-21T15:00+01:00")
    times = clock.instants(a, b, clock.parse_step("15min"))
    assert len(times) == 25 and times[0].hour == 8 and times[-1].hour == 14     # UTC
    a2, b2 = clock.parse_range("2026-03-21T09:00+01:00/15:00")                    # the end's date and zone implied
    assert (a2, b2) == (a, b)
    with pytest.raises(InputError, match="ends before it starts"):
        clock.parse_range("2026-03-21T15:00+01:00/2026-03-21T09:00+01:00")
    with pytest.raises(InputError, match="no time zone"):
        clock.parse_range("2026-03-21T09:00/2026-03-21T15:00")
    with pytest.raises(InputError, match="zero"):
        clock.instants(a, b, dt.timedelta(0))


def test_zones_offsets_names_and_summer_time():
    assert clock.parse_zone("+05:30").utcoffset(None) == dt.timedelta(hours=5, minutes=30)
    assert clock.parse_zone("-03").utcoffset(None) == dt.timedelta(hours=-3)
    with pytest.raises(InputError, match="past"):
        clock.parse_zone("+15:00")
    with pytest.raises(InputError, match="neither"):
        clock.parse_zone("Mars/Olympus_Mons")
    ams = clock.parse_zone("Europe/Amsterdam")
    # 29 March 2026: the clocks go forward, a 23-hour day
    a, b = clock.local_window(dt.date(2026, 3, 29), ams)
    assert b - a == dt.timedelta(hours=23)
    a, b = clock.local_window(dt.date(2026, 3, 21), ams, clock.parse_clock("09:00", "--from"),
                              clock.parse_clock("15:00", "--to"))
    assert (a.hour, b.hour) == (8, 14)
    with pytest.raises(InputError, match="ends before"):
        clock.local_window(dt.date(2026, 3, 21), ams, dt.timedelta(hours=12), dt.timedelta(hours=9))


def test_the_zone_at_a_place():
    assert getattr(clock.zone_at(52.08, 4.31), "key", None) == "Europe/Amsterdam"
    assert clock.zone_at(-33.9, 18.4).utcoffset(dt.datetime(2026, 1, 1)) == dt.timedelta(hours=2)


def test_sun_directions_are_solar_position_turned_to_grid_north():
    when = [dt.datetime(2026, 3, 21, 8, 30, tzinfo=dt.timezone.utc)]
    d, alt = clock.sun_directions(when, 52.0, 5.0, convergence_deg=2.0)
    pos = solar_position(when[0], 52.0, 5.0)
    assert alt[0] == pytest.approx(pos.altitude, abs=F64_ABS)
    azimuth = np.degrees(np.arctan2(d[0, 0], d[0, 1])) % 360.0
    assert azimuth == pytest.approx(pos.azimuth - 2.0, abs=F64_TRANSFORM_ABS)
