"""Sky files (TOML): parse, validate, build a Sky. Every problem is an
InputError naming the file and, where it can be found, the line.

[sky]      type (1-15 or "uniform"), zenith_luminance (cd/m^2) | horizontal_illuminance (lux), colour
[sun]      altitude, azimuth (deg) | latitude, longitude, time (ISO 8601 with offset)
           [, elevation (m), pressure (mbar), temperature (deg C), delta_t (s), grid_convergence (deg)],
           or time alone: the place is the scene origin's (its CRS; skypoint.sky.place),
           direct_normal_illuminance (lux, 0 for none), colour
[sampling] elements | epsilon
"""
from __future__ import annotations

import datetime as dt
import math
import re
import tomllib
from pathlib import Path

import numpy as np

from skypoint import constants, defaults
from skypoint.constants import REC709_LUMA
from skypoint.errors import InputError
from skypoint.sky.cie import parameters
from skypoint.sky.model import Sky, make_sky, make_sun
from skypoint.sky.place import PlaceMismatch, ScenePlace, SunPlace, resolve_sun_place, resolved_toml, scene_place
from skypoint.sky.sun_position import solar_position

#: Brightest zenith luminance (cd/m^2) or illuminance (lux) a sky file may give: ~7x the
#: sun's 133,000 lux above the atmosphere, so no daylight is refused and float32 colours stay finite.
MAX_LUMINOUS = 1e6

TABLES = {
    "sky": ("type", "zenith_luminance", "horizontal_illuminance", "colour"),
    "sun": ("altitude", "azimuth", "latitude", "longitude", "time", "elevation", "pressure",
            "temperature", "delta_t", "grid_convergence", "direct_normal_illuminance", "colour"),
    "sampling": ("elements", "epsilon"),
}


class _Where:
    """Finds the line of a table or key in the TOML text, for error messages."""

    def __init__(self, text: str | None, path: str | None):
        self.lines = [] if text is None else text.splitlines()
        self.path = path

    def line(self, table: str | None, key: str | None = None) -> int | None:
        current = None
        header = re.compile(r"^\s*\[\s*([A-Za-z0-9_\-\"'.]+)\s*\]")
        for number, raw in enumerate(self.lines, start=1):
            m = header.match(raw)
            if m:
                current = m.group(1).strip("\"'")
                if key is None and current == table:
                    return number
                continue
            if key is not None and current == table and re.match(rf"^\s*[\"']?{re.escape(key)}[\"']?\s*=", raw):
                return number
        return None

    def error(self, message: str, table: str | None = None, key: str | None = None) -> InputError:
        line = self.line(table, key) if table is not None else None
        if line is None and key is not None:
            line = self.line(table)
        return InputError(message, self.path, line)


def load_sky(path: str | Path, place: ScenePlace | None = None) -> Sky:
    """Read and validate a sky file. place: where it meets a scene (the scene's
    origin and CRS), for a [sun] given by time without latitude/longitude and
    for the grid convergence; None: no scene."""
    p = Path(path)
    if not p.is_file():
        raise InputError("sky file not found", p)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("not a text (UTF-8) file", p) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            raise InputError(f"malformed TOML: {msg[:m.start()].strip()} (column {m.group(2)})",
                             p, int(m.group(1))) from None
        raise InputError(f"malformed TOML: {msg}", p) from None
    return _build(data, _Where(text, str(p)), place)


def sky_from_dict(data: dict, path: str | Path | None = None, place: ScenePlace | None = None) -> Sky:
    """Validate a parsed sky file (the TOML as a dict) and build the Sky (place: as load_sky)."""
    where = _Where(None, None if path is None else str(path))
    if path is not None and Path(path).is_file():
        try:
            where = _Where(Path(path).read_text(encoding="utf-8"), str(path))
        except (OSError, UnicodeDecodeError):
            pass
    return _build(data, where, place)


def _number(w: _Where, table: str, data: dict, key: str, *, low: float | None = None,
            high: float | None = None, positive: bool = False, unit: str = "") -> float:
    value = data[key]
    name = f"[{table}] {key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise w.error(f"{name} must be a finite number{unit}, got {value!r}", table, key)
    if positive and value <= 0:
        raise w.error(f"{name} must be positive{unit}, got {value!r}", table, key)
    if (low is not None and value < low) or (high is not None and value > high):
        raise w.error(f"{name} must be within [{low:g}, {high:g}]{unit}, got {value!r}", table, key)
    return float(value)


def _colour(w: _Where, table: str, data: dict) -> np.ndarray | None:
    if "colour" not in data:
        return None
    value = data["colour"]
    ok = (isinstance(value, list) and len(value) == 3
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
                  for v in value))
    rgb = np.array(value, dtype=np.float64) if ok else None
    if rgb is None or float(rgb @ REC709_LUMA) <= 0.0:
        raise w.error(f"[{table}] colour must be [r, g, b], three numbers >= 0 with some luminance "
                      f"(linear Rec.709; scaled to luminance 1), got {value!r}", table, "colour")
    return rgb


def _check_keys(w: _Where, table: str | None, data: dict, allowed) -> None:
    for key in data:
        if key not in allowed:
            what = f"table [{key}]" if table is None else f"key '{key}' in [{table}]"
            if table is None:
                raise w.error(f"unknown {what}; valid tables: {', '.join(f'[{t}]' for t in allowed)}",
                              key)
            raise w.error(f"unknown {what}; valid keys: {', '.join(allowed)}", table, key)


def _sky_type(w: _Where, sky: dict) -> int | str:
    if "type" not in sky:
        raise w.error('[sky] needs type (CIE 1-15 or "uniform")', "sky")
    t = sky["type"]
    if t == "uniform" or (isinstance(t, int) and not isinstance(t, bool) and 1 <= t <= 15):
        return t
    raise w.error(f'[sky] type must be a CIE standard sky 1-15 or "uniform", got {t!r}', "sky", "type")


def _time(w: _Where, sun: dict) -> dt.datetime:
    value = sun["time"]
    if isinstance(value, str):
        try:
            value = dt.datetime.fromisoformat(value)
        except ValueError:
            raise w.error(f"[sun] time must be ISO 8601 like 2003-10-17T12:30:30-07:00, got {value!r}",
                          "sun", "time") from None
    if not isinstance(value, dt.datetime):
        raise w.error(f"[sun] time must be a date and time with UTC offset, got {value!r}", "sun", "time")
    if value.tzinfo is None or value.utcoffset() is None:
        raise w.error(f"[sun] time {value.isoformat()} has no UTC offset; add one, e.g. "
                      f"{value.isoformat()}+00:00 or Z", "sun", "time")
    return value


def _sun(w: _Where, sun: dict, place: ScenePlace | None):
    by_angles = "altitude" in sun or "azimuth" in sun
    by_place = any(k in sun for k in ("latitude", "longitude", "time", "grid_convergence"))
    if by_angles == by_place:
        raise w.error("[sun] needs either altitude and azimuth, or latitude, longitude and time "
                      "(not both)", "sun")
    need = ("altitude", "azimuth") if by_angles else ("time",)
    for key in need + ("direct_normal_illuminance",):
        if key not in sun:
            extra = " (lux, 0 for none)" if key == "direct_normal_illuminance" else ""
            raise w.error(f"[sun] needs {key}{extra}", "sun")
    sun_place = None
    if by_angles:
        site_keys = [k for k in ("elevation", "pressure", "temperature", "delta_t") if k in sun]
        if site_keys:
            raise w.error(f"[sun] {site_keys[0]} only applies with latitude/longitude/time", "sun",
                          site_keys[0])
        altitude = _number(w, "sun", sun, "altitude", low=-90, high=90, unit=" (degrees)")
        azimuth = _number(w, "sun", sun, "azimuth", unit=" (degrees)")
    else:
        for key, other in (("latitude", "longitude"), ("longitude", "latitude")):
            if key in sun and other not in sun:
                raise w.error(f"[sun] gives {key} without {other}: give both, or neither to take the place "
                              "from the scene's CRS", "sun", key)
        lat = lon = None
        if "latitude" in sun:
            lat = _number(w, "sun", sun, "latitude", low=-90, high=90, unit=" (degrees)")
            lon = _number(w, "sun", sun, "longitude", low=-180, high=180, unit=" (degrees east)")
        when = _time(w, sun)
        site = {"elevation": 0.0, "pressure": constants.STANDARD_PRESSURE_MBAR,
                "temperature": constants.STANDARD_TEMPERATURE_C, "delta_t": constants.DELTA_T_S}
        for key in site:
            if key in sun:
                site[key] = _number(w, "sun", sun, key, positive=(key == "pressure"))
        sun_place = _sun_place(w, sun, lat, lon, place)
        pos = solar_position(when, sun_place.latitude, sun_place.longitude, **site)
        # true azimuth -> the scene's grid azimuth (+y); convention in skypoint/sky/place.py
        altitude, azimuth = pos.altitude, pos.azimuth - sun_place.convergence_deg
    dni = _number(w, "sun", sun, "direct_normal_illuminance", low=0, high=MAX_LUMINOUS, unit=" (lux)")
    return make_sun(altitude, azimuth, dni, _colour(w, "sun", sun)), sun_place


def _sun_place(w: _Where, sun: dict, lat: float | None, lon: float | None, place: ScenePlace | None) -> SunPlace:
    """The place of a sun given by time: the file's, the scene's, or an error naming the file and key."""
    try:
        found = resolve_sun_place(lat, lon, place)
    except PlaceMismatch as exc:
        raise w.error(str(exc), "sun", "latitude") from None
    except InputError as exc:
        raise w.error(exc.message, "sun", "time") from None
    if found is None:
        why = "there is no scene to take it from" if place is None else "the scene has no CRS to take it from"
        raise w.error(f"[sun] time has no latitude/longitude and {why}: add latitude and longitude to [sun]",
                      "sun", "time")
    if "grid_convergence" in sun:
        # the file's word (a database's resolved copy, or a user's grid without a CRS)
        gamma = _number(w, "sun", sun, "grid_convergence", low=-90, high=90, unit=" (degrees)")
        found = SunPlace(found.latitude, found.longitude, gamma, found.source, found.crs)
    return found


def _sampling(w: _Where, data: dict) -> tuple[int | None, float | None]:
    s = data.get("sampling", {})
    if "elements" in s and "epsilon" in s:
        raise w.error("[sampling] give elements or epsilon, not both", "sampling", "epsilon")
    elements = epsilon = None
    if "elements" in s:
        n = s["elements"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise w.error(f"[sampling] elements must be an integer >= 1, got {n!r}", "sampling", "elements")
        if n > defaults.SKY.max_elements:
            raise w.error(f"[sampling] elements must be at most {defaults.SKY.max_elements:,} (the cap an epsilon "
                          f"has), got {n!r}", "sampling", "elements")
        elements = n
    if "epsilon" in s:
        epsilon = _number(w, "sampling", s, "epsilon", positive=True, unit=" (cd/m^2 sr)")
    return elements, epsilon


def _build(data: dict, w: _Where, place: ScenePlace | None = None) -> Sky:
    _check_keys(w, None, data, TABLES)
    for table, allowed in TABLES.items():
        if table in data:
            if not isinstance(data[table], dict):
                raise w.error(f"'{table}' must be a table [{table}]", table)
            _check_keys(w, table, data[table], allowed)
    if "sky" not in data:
        raise w.error("missing table [sky] (type and zenith_luminance or horizontal_illuminance)")
    sky = data["sky"]
    sky_type = _sky_type(w, sky)
    has_lz, has_dv = "zenith_luminance" in sky, "horizontal_illuminance" in sky
    if has_lz == has_dv:
        raise w.error("[sky] needs exactly one of zenith_luminance (cd/m^2) or horizontal_illuminance "
                      f"(lux), got {'both' if has_lz else 'neither'}", "sky")
    key = "zenith_luminance" if has_lz else "horizontal_illuminance"
    scale = _number(w, "sky", sky, key, positive=True, unit=" (cd/m^2)" if has_lz else " (lux)")
    if scale > MAX_LUMINOUS:
        raise w.error(f"[sky] {key} must be at most {MAX_LUMINOUS:g}{' (cd/m^2)' if has_lz else ' (lux)'}, "
                      f"past any daylight, got {sky[key]!r}", "sky", key)
    sun, sun_place = _sun(w, data["sun"], place) if "sun" in data else (None, None)
    needs_sun = parameters(sky_type).sun_relative
    if needs_sun and sun is None:
        raise w.error(f"CIE sky type {sky_type} is relative to the sun: add [sun] with altitude and "
                      "azimuth, or latitude, longitude and time (types 1, 3, 5 and uniform need none)",
                      "sky", "type")
    if needs_sun and sun.altitude_deg < 0.0:
        raise w.error(f"the sun is below the horizon (altitude {sun.altitude_deg:.2f} deg) but CIE sky "
                      f"type {sky_type} is relative to the sun; use type 1, 3, 5 or uniform, or a "
                      "time with the sun up", "sun")
    elements, epsilon = _sampling(w, data)
    return make_sky(sky_type, **{key: scale}, sun=sun, colour=_colour(w, "sky", sky),
                    default_elements=elements, default_epsilon=epsilon, source=w.path, place=sun_place)


def sky_for_scene(path, scene) -> tuple:
    """(Sky, text) of the sky file at `path` read for `scene`: its sun's place
    from the scene where the file gives only a time, and the text made
    standalone (resolved_toml) when the scene supplied the place, so the
    database's copy reads back to the same sun without the scene."""
    sky = load_sky(path, place=scene_place(scene))
    text = Path(path).read_text(encoding="utf-8")
    if sky.place is not None and sky.place.crs is not None:
        text = resolved_toml(text, sky.place)
    return sky, text
