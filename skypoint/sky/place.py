"""The sun's place from the scene: the latitude and longitude of the scene's
origin, and the meridian convergence that turns the sun's azimuth from true
north to the scene's grid north (docs/sky.md#the-sun-from-the-models-place).

Plain values only (an origin tuple and a CRS id), so the sky tier needs no Scene.

Convention: the convergence gamma is the angle from TRUE north to GRID north
(+y), clockwise positive, in degrees. On a transverse Mercator grid (UTM,
Gauss-Krueger) gamma ~ (lon - lon0) * sin(lat): positive east of the central
meridian in the northern hemisphere, where the meridians lean towards the
central meridian and grid north points east of true north. A direction with
true azimuth A (clockwise from true north) has grid azimuth A - gamma: grid
north itself has true azimuth gamma and grid azimuth 0. This is the sign of
PROJ's own meridian_convergence (pyproj Proj.get_factors), checked in
tests/core/test_sky_place.py against a finite difference of the projection
and the transverse Mercator series.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from skypoint.errors import InputError

#: Farthest (degrees of latitude or longitude) a sky file's own latitude/longitude may lie from the
#: scene origin's: a degree is ~111 km, so past it the file describes another place than the model.
MAX_PLACE_MISMATCH_DEG = 1.0


@dataclass(frozen=True)
class ScenePlace:
    """Where a sky meets a scene: the scene's float64 world origin and its CRS
    (a normalised id such as "EPSG:7415", or None when the scene has none)."""

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    crs: str | None = None


@dataclass(frozen=True)
class SunPlace:
    """The place a sun was computed for.

    latitude, longitude: degrees (north, east positive) the solar position used.
    convergence_deg: angle from true north to grid north, clockwise (the sun's
        grid azimuth is its true azimuth minus this); 0 without a CRS.
    source: "scene origin" (from the CRS) or "sky file" (the file's own keys).
    crs: the scene's CRS id, or None.
    """

    latitude: float
    longitude: float
    convergence_deg: float
    source: str
    crs: str | None = None

    def describe(self) -> str:
        """One line, e.g. 'sun place 52.0800 N 4.3100 E (scene origin, EPSG:7415), grid convergence -0.85 deg'."""
        ns = "N" if self.latitude >= 0 else "S"
        ew = "E" if self.longitude >= 0 else "W"
        where = self.source if self.crs is None else f"{self.source}, {self.crs}"
        if self.crs is None and self.convergence_deg == 0.0:
            turn = "no grid convergence (no scene CRS: +y is true north)"
        else:
            turn = f"grid convergence {self.convergence_deg:+.4f} deg (grid azimuth = true azimuth - convergence)"
        return f"sun place {abs(self.latitude):.4f} {ns} {abs(self.longitude):.4f} {ew} ({where}), {turn}"


def _crs(crs: str):
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        full = CRS.from_user_input(crs)
    except CRSError as exc:
        raise InputError(f"the scene's CRS {crs!r} is not one pyproj knows ({exc})") from None
    horizontal = full.sub_crs_list[0] if full.is_compound else full
    return full, horizontal


def origin_place(origin, crs: str) -> tuple[float, float, float]:
    """(latitude, longitude, convergence_deg) of the world point `origin` (x, y[, z]) in `crs`.

    The latitude/longitude are on the CRS's own datum (its geodetic CRS:
    Amersfoort for RD New, ETRS89 for ETRS89 / UTM): no datum shift and no grid
    files; a datum's metres from WGS 84 are ~1e-5 degrees, nothing for the sun.
    The convergence is PROJ's meridian_convergence (see the module's convention).
    """
    from pyproj import Proj, Transformer

    _, horizontal = _crs(crs)
    x, y = float(origin[0]), float(origin[1])
    if horizontal.is_geographic:
        # degrees already (the loader projects geographic models, so this is a fallback): no grid to turn
        to_geo = Transformer.from_crs(horizontal, horizontal.geodetic_crs, always_xy=True)
        lon, lat = to_geo.transform(x, y)
        return float(lat), float(lon), 0.0
    if not horizontal.is_projected:
        raise InputError(f"the scene's CRS {crs} is neither projected nor geographic; add latitude and "
                         "longitude to [sun]")
    to_geo = Transformer.from_crs(horizontal, horizontal.geodetic_crs, always_xy=True)
    lon, lat = to_geo.transform(x, y)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise InputError(f"the scene origin ({x:.3f}, {y:.3f}) lies outside the area of {crs}; "
                         "add latitude and longitude to [sun]")
    factors = Proj(horizontal).get_factors(lon, lat)
    return float(lat), float(lon), float(factors.meridian_convergence)


def resolve_sun_place(latitude: float | None, longitude: float | None, place: ScenePlace | None) -> SunPlace | None:
    """The place for a sun given by time: the file's latitude/longitude (None when
    it has none) and where the sky meets a scene (None: no scene).

    - file lat/lon, no scene or a scene without CRS: as before, no convergence;
    - no file lat/lon: the scene origin's place and convergence (its CRS needed);
    - both: the file's lat/lon for the sun, the convergence at the scene origin
      (the file's azimuths are true, the scene's +y is grid north), and an
      error when they lie more than MAX_PLACE_MISMATCH_DEG apart.
    Returns None when there is no place at all (the caller's error names the file and key).
    """
    has_file = latitude is not None and longitude is not None
    if place is None or place.crs is None:
        return SunPlace(latitude, longitude, 0.0, "sky file") if has_file else None
    lat0, lon0, gamma = origin_place(place.origin, place.crs)
    if not has_file:
        return SunPlace(lat0, lon0, gamma, "scene origin", place.crs)
    dlon = (longitude - lon0 + 180.0) % 360.0 - 180.0
    if abs(latitude - lat0) > MAX_PLACE_MISMATCH_DEG or abs(dlon) > MAX_PLACE_MISMATCH_DEG:
        raise PlaceMismatch(f"[sun] latitude/longitude {latitude:.4f}, {longitude:.4f} lie more than "
                            f"{MAX_PLACE_MISMATCH_DEG:g} degree from the scene origin's {lat0:.4f}, {lon0:.4f} "
                            f"({place.crs}); fix them or leave them out to use the scene's place")
    return SunPlace(latitude, longitude, gamma, "sky file", place.crs)


def scene_place(scene) -> ScenePlace:
    """The ScenePlace of anything with .origin and .crs (a Scene; older ones without them: no CRS)."""
    origin = tuple(float(v) for v in getattr(scene, "origin", (0.0, 0.0, 0.0)))
    return ScenePlace(origin, getattr(scene, "crs", None))


def place_line(sky) -> str | None:
    """The line the commands print for a sky's sun place, or None when its sun came from angles."""
    return None if getattr(sky, "place", None) is None else sky.place.describe()


class PlaceMismatch(ValueError):
    """The sky file's place and the scene's disagree (the reader adds the file and line)."""


def resolved_toml(text: str, sun_place: SunPlace) -> str:
    """The sky file's text made standalone: its [sun] given the latitude,
    longitude and grid_convergence the scene supplied, so a database's copy of
    the sky reads back to the same sun without the scene. The original text is
    kept above as comments."""
    import tomllib

    data = tomllib.loads(text)
    sun = dict(data.get("sun", {}))
    sun["latitude"] = sun_place.latitude
    sun["longitude"] = sun_place.longitude
    sun["grid_convergence"] = sun_place.convergence_deg
    data["sun"] = sun
    head = [f"# resolved against the scene by skypoint: {sun_place.describe()}", "# the sky file as given:"]
    head += [f"# {line}" if line else "#" for line in text.splitlines()]
    body = []
    for table, values in data.items():
        body.append(f"[{table}]")
        body += [f"{key} = {_toml_value(value)}" for key, value in values.items()]
    return "\n".join(head + body) + "\n"


def _toml_value(value) -> str:
    import datetime as dt
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (dt.datetime, dt.date, dt.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")
