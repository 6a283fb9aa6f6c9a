"""The sun from the model's place: the scene origin's latitude/longitude and
the meridian convergence (skypoint/sky/place.py) at Den Haag (RD New) and
Ingolstadt (UTM 32N) against pyproj's own numbers and independent formulas,
the sun's grid azimuth from them, and the errors."""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from skypoint.errors import InputError
from skypoint.scene import make_scene
from skypoint.sky import sky_from_dict
from skypoint.sky.place import ScenePlace, origin_place, resolved_toml, scene_place
from skypoint.sky.spec import load_sky
from skypoint.sky.sun_position import solar_position

from helpers import CITIES
from tolerances import CONVERGENCE_FORMULA_DEG, DATUM_DEG, F64_ABS, FINITE_DIFFERENCE_DEG

import pyproj  # a dependency: a missing one fails, never skips

TIME = "2024-06-21T14:30:00+02:00"
SKY = f"""# a clear afternoon; the place comes from the scene
[sky]
type = 12
horizontal_illuminance = 20000.0

[sun]
time = {TIME}
direct_normal_illuminance = 80000.0
"""


def sidecar_origin(city: str) -> tuple[tuple[float, float, float], str]:
    """The world bounding-box centre of a city's sidecar and its CRS ("EPSG:7415 (...)" -> "EPSG:7415")."""
    f = CITIES / city / f"{city}.json"
    if not f.is_file():
        pytest.skip(f"no {f} (set SKYPOINT_CITIES)")
    d = json.loads(f.read_text())
    lo, hi = np.array(d["bbox_world"]["min"]), np.array(d["bbox_world"]["max"])
    centre = (lo + hi) / 2
    return (float(centre[0]), float(centre[1]), float(lo[2])), d["crs"]["original"].split()[0]


def horizontal(crs: str):
    c = pyproj.CRS(crs)
    return c.sub_crs_list[0] if c.is_compound else c


def finite_difference_convergence(crs: str, lat: float, lon: float) -> float:
    """Grid north's angle clockwise from true north: minus the grid azimuth of a step due north,
    from the forward projection only (no get_factors)."""
    h = horizontal(crs)
    fwd = pyproj.Transformer.from_crs(h.geodetic_crs, h, always_xy=True)
    x0, y0 = fwd.transform(lon, lat)
    x1, y1 = fwd.transform(lon, lat + 1e-5)
    return -math.degrees(math.atan2(x1 - x0, y1 - y0))


def tm_series_convergence(lat: float, lon: float, lon0: float) -> float:
    """Transverse Mercator convergence, the series to the third order in the longitude difference
    (e.g. Snyder 1987, eq. 8-21 style; eta^2 = e'^2 cos^2 phi on GRS80)."""
    phi, dl = math.radians(lat), math.radians(lon - lon0)
    e2 = 0.00669438002290
    eta2 = e2 / (1 - e2) * math.cos(phi) ** 2
    g = dl * math.sin(phi) * (1 + dl**2 * math.cos(phi) ** 2 / 3 * (1 + 3 * eta2 + 2 * eta2**2))
    return math.degrees(g)


def stereographic_convergence(lat: float, lon: float, lat0: float, lon0: float) -> float:
    """Convergence of an oblique stereographic projection on the sphere (RD New's, at the geodetic
    latitude: its Gaussian sphere differs by far less than the bound)."""
    p, p0, d = math.radians(lat), math.radians(lat0), math.radians(lon - lon0)
    return math.degrees(math.atan2(math.sin(d) * (math.sin(p) + math.sin(p0)),
                                   math.cos(p) * math.cos(p0) + (1 + math.sin(p) * math.sin(p0)) * math.cos(d)))


@pytest.mark.parametrize("city", ["denhaag", "ingolstadt"])
def test_origin_place_against_pyproj(city):
    origin, crs = sidecar_origin(city)
    lat, lon, gamma = origin_place(origin, crs)
    h = horizontal(crs)
    # pyproj's own numbers: the inverse projection and PROJ's meridian convergence
    lon_p, lat_p = pyproj.Transformer.from_crs(h, h.geodetic_crs, always_xy=True).transform(origin[0], origin[1])
    assert (lat, lon) == pytest.approx((lat_p, lon_p), abs=F64_ABS)
    assert gamma == pytest.approx(pyproj.Proj(h).get_factors(lon_p, lat_p).meridian_convergence, abs=F64_ABS)
    # and through to WGS 84 (a datum shift of metres)
    lon_w, lat_w = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(origin[0], origin[1])
    assert (lat, lon) == pytest.approx((lat_w, lon_w), abs=DATUM_DEG)
    # the sign: grid north lies gamma clockwise from true north (a step north, projected)
    assert gamma == pytest.approx(finite_difference_convergence(crs, lat, lon), abs=FINITE_DIFFERENCE_DEG)


def test_den_haag_convergence_formula():
    origin, crs = sidecar_origin("denhaag")
    lat, lon, gamma = origin_place(origin, crs)
    assert crs == "EPSG:7415"
    assert 52.0 < lat < 52.2 and 4.2 < lon < 4.4
    # RD New: oblique stereographic about 52.156160556 N, 5.387638889 E; west of it, so gamma < 0
    assert gamma == pytest.approx(stereographic_convergence(lat, lon, 52.156160556, 5.387638889),
                                  abs=CONVERGENCE_FORMULA_DEG)
    assert gamma == pytest.approx((lon - 5.387638889) * math.sin(math.radians(lat)), abs=CONVERGENCE_FORMULA_DEG)
    assert gamma < 0


@pytest.mark.parametrize("crs", ["EPSG:32632", "EPSG:25832"])
def test_ingolstadt_convergence_utm_series(crs):
    origin, sidecar_crs = sidecar_origin("ingolstadt")
    assert sidecar_crs == "EPSG:32632"
    lat, lon, gamma = origin_place(origin, crs)
    assert 48.7 < lat < 48.8 and 11.3 < lon < 11.5
    # UTM 32N: central meridian 9 E; east of it in the north, so gamma > 0
    assert gamma == pytest.approx(tm_series_convergence(lat, lon, 9.0), abs=CONVERGENCE_FORMULA_DEG)
    assert gamma > 0


@pytest.mark.parametrize("city", ["denhaag", "ingolstadt"])
def test_grid_azimuth(city):
    origin, crs = sidecar_origin(city)
    lat, lon, gamma = origin_place(origin, crs)
    sky = sky_from_dict(tomllib.loads(SKY), place=ScenePlace(origin, crs))
    true = solar_position(tomllib.loads(SKY)["sun"]["time"], lat, lon)
    assert sky.place.source == "scene origin" and sky.place.crs == crs
    assert (sky.place.latitude, sky.place.longitude, sky.place.convergence_deg) == (lat, lon, gamma)
    assert sky.sun.altitude_deg == pytest.approx(true.altitude, abs=F64_ABS)
    assert sky.sun.azimuth_deg == pytest.approx((true.azimuth - gamma) % 360.0, abs=F64_ABS)
    # the direction: the true one turned anticlockwise (seen from above) by gamma when gamma > 0
    zen, az = math.radians(90 - true.altitude), math.radians(true.azimuth - gamma)
    np.testing.assert_allclose(sky.sun.direction, [math.sin(zen) * math.sin(az), math.sin(zen) * math.cos(az),
                                                    math.cos(zen)], atol=F64_ABS)
    line = sky.place.describe()
    assert "\n" not in line and f"({'scene origin'}, {crs})" in line and f"{gamma:+.4f} deg" in line


def test_explicit_place_with_crs_gets_the_convergence():
    origin, crs = sidecar_origin("ingolstadt")
    _, _, gamma = origin_place(origin, crs)
    data = tomllib.loads(SKY)
    data["sun"].update(latitude=48.7, longitude=11.5)
    sky = sky_from_dict(data, place=ScenePlace(origin, crs))
    true = solar_position(data["sun"]["time"], 48.7, 11.5)
    assert (sky.place.latitude, sky.place.longitude, sky.place.source) == (48.7, 11.5, "sky file")
    assert sky.sun.azimuth_deg == pytest.approx((true.azimuth - gamma) % 360.0, abs=F64_ABS)


def test_without_crs_exactly_as_before(tmp_path):
    data = tomllib.loads(SKY)
    data["sun"].update(latitude=52.1, longitude=4.3)
    before = sky_from_dict(data)
    for place in (None, ScenePlace(), ScenePlace((1e5, 4e5, 0.0), None)):
        after = sky_from_dict(data, place=place)
        assert after.fingerprint() == before.fingerprint()
        assert after.sun.azimuth_deg == before.sun.azimuth_deg
        assert after.place.convergence_deg == 0.0 and after.place.crs is None


def one_line_error(tmp_path, text: str, place) -> str:
    f = tmp_path / "sky.toml"
    f.write_text(text)
    with pytest.raises(InputError) as info:
        load_sky(f, place=place)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{f}:")
    return msg


def test_no_place_errors(tmp_path):
    line = SKY.splitlines().index(f"time = {TIME}") + 1
    msg = one_line_error(tmp_path, SKY, ScenePlace((0.0, 0.0, 0.0), None))
    assert f"sky.toml:{line}: [sun] time has no latitude/longitude and the scene has no CRS" in msg
    assert "add latitude and longitude to [sun]" in msg
    msg = one_line_error(tmp_path, SKY, None)
    assert f"sky.toml:{line}: [sun] time has no latitude/longitude and there is no scene" in msg
    msg = one_line_error(tmp_path, SKY.replace("[sun]\n", "[sun]\nlatitude = 50.0\n"), None)
    assert "[sun] gives latitude without longitude" in msg


def test_place_far_from_the_scene_origin(tmp_path):
    origin, crs = sidecar_origin("denhaag")
    text = SKY.replace("[sun]\n", "[sun]\nlatitude = 48.76\nlongitude = 11.42\n")   # Ingolstadt's, not Den Haag's
    msg = one_line_error(tmp_path, text, ScenePlace(origin, crs))
    assert "sky.toml:7: [sun] latitude/longitude 48.7600, 11.4200 lie more than 1 degree from the scene origin" in msg
    assert "EPSG:7415" in msg
    # within a degree: accepted
    near = SKY.replace("[sun]\n", "[sun]\nlatitude = 52.5\nlongitude = 4.9\n")
    (tmp_path / "near.toml").write_text(near)
    assert load_sky(tmp_path / "near.toml", place=ScenePlace(origin, crs)).place.latitude == 52.5


def test_unknown_crs_is_one_line(tmp_path):
    msg = one_line_error(tmp_path, SKY, ScenePlace((0.0, 0.0, 0.0), "EPSG:999999"))
    assert "the scene's CRS 'EPSG:999999' is not one pyproj knows" in msg


def test_resolved_toml_reads_back_without_the_scene():
    origin, crs = sidecar_origin("denhaag")
    sky = sky_from_dict(tomllib.loads(SKY), place=ScenePlace(origin, crs))
    text = resolved_toml(SKY, sky.place)
    again = sky_from_dict(tomllib.loads(text))           # as the database reads its copy back
    assert again.fingerprint() == sky.fingerprint()
    assert again.sun.azimuth_deg == sky.sun.azimuth_deg
    assert again.place.convergence_deg == sky.place.convergence_deg
    assert "# # a clear afternoon; the place comes from the scene" in text


def test_scene_place_of_a_scene():
    scene = make_scene([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert scene_place(scene) == ScenePlace((0.0, 0.0, 0.0), None)
    placed = dataclasses.replace(scene, origin=(678111.0, 5403701.0, 412.0), crs="EPSG:25832")
    assert scene_place(placed) == ScenePlace((678111.0, 5403701.0, 412.0), "EPSG:25832")
