"""Coordinate reference systems as city files state them, normalised to one
id ("EPSG:<code>"), and a geographic model projected to metres.

    normalise_crs("urn:ogc:def:crs:EPSG::28992")           -> "EPSG:28992"
    normalise_crs("https://www.opengis.net/def/crs/EPSG/0/7415") -> "EPSG:7415"
    normalise_crs("urn:adv:crs:ETRS89_UTM32*DE_DHHN2016_NH") -> "EPSG:25832"

pyproj validates the codes and does the projection.
"""
from __future__ import annotations

import re
from functools import lru_cache
from os import PathLike

import numpy as np

from skypoint.errors import InputError

#: The German AdV URNs' horizontal part (urn:adv:crs:<horizontal>*<height>) by family.
ADV_HORIZONTAL = {
    "ETRS89_UTM32": 25832, "ETRS89_UTM33": 25833,
    "DE_DHDN_3GK2": 31466, "DE_DHDN_3GK3": 31467, "DE_DHDN_3GK4": 31468, "DE_DHDN_3GK5": 31469,
    "ETRS89": 4258, "ETRS89_LAT-LON": 4258, "ETRS89_LAT_LON": 4258,
}
_EPSG_CODE = re.compile(r"^(?:EPSG\s*:\s*)?(\d+)$", re.IGNORECASE)
_URN = re.compile(r"^urn:(?:x-)?ogc:def:crs:EPSG:[\d.]*:(\d+)$", re.IGNORECASE)
_URL = re.compile(r"^https?://www\.opengis\.net/def/crs/EPSG/[\d.]+/(\d+)$", re.IGNORECASE)
_COMPOUND_URN = re.compile(r"^urn:(?:x-)?ogc:def:crs,(.+)$", re.IGNORECASE)
_COMPOUND_PART = re.compile(r"^crs:EPSG:[\d.]*:(\d+)$", re.IGNORECASE)


def normalise_crs(text: str | int | None, path: str | PathLike | None = None) -> str | None:
    """A CRS as a file states it -> "EPSG:<code>" (or WKT where it has no code),
    None for none stated; InputError (naming `path`) for an unknown one."""
    if text is None:
        return None
    if isinstance(text, int):
        return _checked(text, str(text), path)
    s = str(text).strip()
    if not s:
        return None
    for pattern in (_EPSG_CODE, _URN, _URL):
        m = pattern.match(s)
        if m:
            return _checked(int(m.group(1)), s, path)
    m = _COMPOUND_URN.match(s)
    if m:
        codes = []
        for part in m.group(1).split(","):
            pm = _COMPOUND_PART.match(part.strip())
            if pm is None:
                raise InputError(f"unknown CRS '{s}' (a compound URN of EPSG codes was expected)", path)
            codes.append(int(pm.group(1)))
        for c in codes:
            _checked(c, s, path)
        return _compound(tuple(codes)) or f"EPSG:{codes[0]}"
    if s.lower().startswith("urn:adv:crs:"):
        horizontal = s[len("urn:adv:crs:"):].split("*")[0].upper()
        if horizontal in ADV_HORIZONTAL:
            return f"EPSG:{ADV_HORIZONTAL[horizontal]}"
        raise InputError(f"unknown CRS '{s}' (AdV families known: {', '.join(sorted(ADV_HORIZONTAL))})", path)
    return _by_pyproj(s, path)


def _checked(code: int, text: str, path) -> str:
    if not _known_epsg(code):
        raise InputError(f"unknown CRS '{text}' (no EPSG code {code}); give an EPSG code such as EPSG:28992", path)
    return f"EPSG:{code}"


@lru_cache(maxsize=256)
def _known_epsg(code: int) -> bool:
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        CRS.from_epsg(code)
    except CRSError:
        return False
    return True


@lru_cache(maxsize=64)
def _compound(codes: tuple[int, ...]) -> str | None:
    """The EPSG code of a compound CRS (e.g. 28992 + 5709 -> 7415), where EPSG has one."""
    from pyproj import CRS
    from pyproj.crs import CompoundCRS

    try:
        crs = CompoundCRS("compound", [CRS.from_epsg(c) for c in codes])
        code = crs.to_epsg(min_confidence=90)
    except Exception:   # pyproj has no such compound: the horizontal code is returned instead
        return None
    return None if code is None else f"EPSG:{code}"


def _by_pyproj(s: str, path) -> str:
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(s)
    except CRSError:
        raise InputError(f"unknown CRS '{s[:80]}'; give an EPSG code (EPSG:n), an OGC URN or URL", path) from None
    code = crs.to_epsg()
    return f"EPSG:{code}" if code is not None else crs.to_wkt()


def is_geographic(crs: str | None) -> bool:
    """True for a CRS in degrees (latitude/longitude)."""
    if crs is None:
        return False
    from pyproj import CRS

    return bool(CRS.from_user_input(crs).is_geographic)


def geographic_to_utm(vertices: np.ndarray, crs: str) -> tuple[np.ndarray, str]:
    """(V, 3) vertices in a geographic CRS, in that CRS's own axis order (as
    GML and the EPSG registry give it: latitude first for EPSG:4326/6697) ->
    (V, 3) UTM metres (x easting, y northing, z unchanged) in the zone of
    their centre, and that zone's id ("EPSG:326zz" north, "EPSG:327zz" south)."""
    from pyproj import CRS, Transformer

    src = CRS.from_user_input(crs)
    if src.is_compound:
        src = src.sub_crs_list[0]
    elif len(src.axis_info) > 2:
        src = src.to_2d()
    lat_first = src.axis_info[0].direction.lower() == "north"
    v = np.asarray(vertices, dtype=np.float64)
    lat, lon = (v[:, 0], v[:, 1]) if lat_first else (v[:, 1], v[:, 0])
    lat_c = 0.5 * (float(lat.min()) + float(lat.max()))
    lon_c = 0.5 * (float(lon.min()) + float(lon.max()))
    zone = min(60, int(np.floor((lon_c + 180.0) / 6.0)) + 1)
    code = (32600 if lat_c >= 0 else 32700) + zone
    tr = Transformer.from_crs(src, CRS.from_epsg(code), always_xy=True)
    east, north = tr.transform(lon, lat)
    out = np.column_stack([np.asarray(east, np.float64), np.asarray(north, np.float64), v[:, 2]])
    return out, f"EPSG:{code}"
