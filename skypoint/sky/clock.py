"""Times for the whole project: ISO 8601 instants, ranges "A/B" with a step,
a local date and time zone turned into UTC instants, and the sun's direction
at each instant (docs/sunhours.md#time).

Every instant is an aware datetime: a time without a UTC offset or zone is an
InputError, never read as local or as UTC. Zones are "Z"/"UTC", a fixed offset
"+HH:MM" or an IANA name ("Europe/Amsterdam", through zoneinfo and the tzdata
package); zone_at() finds the IANA zone of a latitude/longitude (timezonefinder).
The sun's direction is skypoint.sky.sun_position.solar_position, turned from
true to grid north by the place's convergence (skypoint/sky/place.py).
"""
from __future__ import annotations

import datetime as dt
import re
from typing import Sequence

import numpy as np

from skypoint.errors import InputError

UTC = dt.timezone.utc
#: Step units accepted by parse_step, in seconds.
STEP_UNITS = {"s": 1, "sec": 1, "min": 60, "m": 60, "h": 3600, "hour": 3600, "d": 86400, "day": 86400}
_STEP = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*([a-z]+)\s*$")
_OFFSET = re.compile(r"^([+-])(\d{1,2}):?(\d{2})?$")
_HHMM = re.compile(r"^(\d{1,2}):(\d{2})(?::(\d{2}))?$")


def parse_zone(text: str, where: str = "--tz") -> dt.tzinfo:
    """'Z', 'UTC', '+01:00' / '-0330' / '+2', or an IANA name -> a tzinfo."""
    t = text.strip()
    if t.upper() in ("Z", "UTC", "GMT"):
        return UTC
    m = _OFFSET.match(t)
    if m:
        hours, minutes = int(m.group(2)), int(m.group(3) or 0)
        if hours > 14 or minutes > 59 or hours * 60 + minutes > 14 * 60:
            raise InputError(f"UTC offset {text!r} is past +-14:00", where)
        sign = 1 if m.group(1) == "+" else -1
        return dt.timezone(sign * dt.timedelta(hours=hours, minutes=minutes))
    from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

    try:
        return ZoneInfo(t)
    except (ZoneInfoNotFoundError, ValueError):
        raise InputError(f"{text!r} is neither a UTC offset like +01:00 nor a time zone name like "
                         "Europe/Amsterdam", where) from None


def zone_at(latitude: float, longitude: float) -> dt.tzinfo:
    """The IANA zone in force at a latitude/longitude (degrees; timezonefinder's
    offline boundaries, the open sea as Etc/GMT±N)."""
    from zoneinfo import ZoneInfo

    from timezonefinder import TimezoneFinder

    name = TimezoneFinder().timezone_at(lng=float(longitude), lat=float(latitude))
    if name is None:
        raise InputError(f"no time zone is known at {latitude:.4f}, {longitude:.4f}; give --tz", "--tz")
    return ZoneInfo(name)


def zone_name(zone: dt.tzinfo, when: dt.datetime | None = None) -> str:
    """A zone as the commands print it: 'Europe/Amsterdam (+01:00)' or '+01:00'."""
    when = when or dt.datetime.now(UTC)
    offset = when.astimezone(zone).strftime("%z")
    offset = f"{offset[:3]}:{offset[3:]}"
    key = getattr(zone, "key", None)
    return f"{key} ({offset})" if key else offset


def parse_instant(text: str, where: str = "--time", zone: dt.tzinfo | None = None) -> dt.datetime:
    """An ISO 8601 date and time with a UTC offset ('2026-03-21T12:00+01:00',
    '...Z') -> an aware datetime. Without an offset: InputError, unless `zone`
    is given (then the time is local time in it)."""
    t = text.strip()
    try:
        when = dt.datetime.fromisoformat(t[:-1] + "+00:00" if t[-1:] in "zZ" and t else t)
    except ValueError:
        raise InputError(f"{text!r} is not an ISO 8601 date and time like 2026-03-21T12:00+01:00", where) from None
    if when.tzinfo is None or when.utcoffset() is None:
        if zone is None:
            raise InputError(f"the time {text!r} has no time zone; add an offset like {t}+01:00 or Z (UTC)", where)
        when = when.replace(tzinfo=zone)
    return when


def parse_step(text: str, where: str = "--step") -> dt.timedelta:
    """'15min', '1min', '1h', '30s', '1d' -> a positive timedelta (zero or negative: InputError)."""
    m = _STEP.match(text.lower())
    if not m or m.group(2) not in STEP_UNITS:
        raise InputError(f"{text!r} is not a step like 1min, 15min, 1h or 30s", where)
    seconds = float(m.group(1)) * STEP_UNITS[m.group(2)]
    if seconds <= 0:
        raise InputError(f"the step {text!r} is zero; give a positive step like 1min", where)
    return dt.timedelta(seconds=seconds)


def parse_range(text: str, where: str = "--times", zone: dt.tzinfo | None = None) -> tuple[dt.datetime, dt.datetime]:
    """'A/B' (ISO 8601 instants, B's date may be left out: '2026-03-21T09:00+01:00/15:00')
    -> (start, end), end >= start (else InputError)."""
    if text.count("/") != 1:
        raise InputError(f"{text!r} is not a range START/END of ISO 8601 times", where)
    a, b = text.split("/")
    start = parse_instant(a, where, zone)
    if _HHMM.match(b.strip()):     # the end on the start's date and zone
        end = parse_instant(f"{start.date().isoformat()}T{b.strip()}", where, start.tzinfo)
    else:
        end = parse_instant(b, where, zone)
    if end < start:
        raise InputError(f"the range {text!r} ends before it starts", where)
    return start, end


def instants(start: dt.datetime, end: dt.datetime, step: dt.timedelta, where: str = "--step") -> list[dt.datetime]:
    """start, start + step, ... up to and including end (UTC datetimes)."""
    if step <= dt.timedelta(0):
        raise InputError("the step is zero; give a positive step like 1min", where)
    if end < start:
        raise InputError(f"the range {start.isoformat()}/{end.isoformat()} ends before it starts", where)
    n = int((end - start) / step) + 1
    s = start.astimezone(UTC)
    return [s + k * step for k in range(n)]


def parse_date(text: str, where: str = "--date") -> dt.date:
    """'YYYY-MM-DD' -> a date."""
    try:
        return dt.date.fromisoformat(text.strip())
    except ValueError:
        raise InputError(f"{text!r} is not a date like 2026-03-21", where) from None


def parse_clock(text: str, where: str) -> dt.timedelta:
    """A local clock time 'HH:MM[:SS]' (00:00 to 24:00) -> the time since midnight."""
    m = _HHMM.match(text.strip())
    if not m:
        raise InputError(f"{text!r} is not a clock time like 06:00", where)
    h, mi, s = int(m.group(1)), int(m.group(2)), int(m.group(3) or 0)
    if mi > 59 or s > 59 or h > 24 or (h == 24 and (mi or s)):
        raise InputError(f"{text!r} is not a clock time from 00:00 to 24:00", where)
    return dt.timedelta(hours=h, minutes=mi, seconds=s)


def local_window(date: dt.date, zone: dt.tzinfo, start: dt.timedelta = dt.timedelta(0),
                 end: dt.timedelta = dt.timedelta(hours=24)) -> tuple[dt.datetime, dt.datetime]:
    """The UTC instants of local wall-clock times start..end (since midnight) on
    `date` in `zone`; a window that ends before it starts is an InputError."""
    if end <= start:
        raise InputError(f"the window {_hhmm(start)} to {_hhmm(end)} ends before it starts", "--to")
    midnight = dt.datetime.combine(date, dt.time(0))

    def at(offset: dt.timedelta) -> dt.datetime:
        local = midnight + offset       # 24:00 is the next day's 00:00 in the same zone's rules
        return local.replace(tzinfo=zone).astimezone(UTC)
    return at(start), at(end)


def _hhmm(t: dt.timedelta) -> str:
    minutes = int(t.total_seconds() // 60)
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def sun_directions(times: Sequence[dt.datetime], latitude: float, longitude: float,
                   convergence_deg: float = 0.0, elevation: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) float64 unit vectors towards the sun in the scene's grid (x east,
    y grid north, z up) and (T,) its apparent altitudes (degrees), at each
    aware instant (NREL SPA, standard atmosphere)."""
    from skypoint.sky.sun_position import solar_position
    from skypoint.sky.types import direction_from_angles

    zen, az = np.empty(len(times)), np.empty(len(times))
    for k, when in enumerate(times):
        pos = solar_position(when, latitude, longitude, elevation)
        zen[k], az[k] = pos.zenith, pos.azimuth - convergence_deg
    return direction_from_angles(np.radians(zen), np.radians(az)), 90.0 - zen
