"""Sunlight hours (skypoint.light.sunhours): the sampled count against one
plain ray a minute, closed-form day lengths, a south wall at the equinox,
polar night and midnight sun."""
from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from skypoint.light.rays import ray_caster
from skypoint.light.sunhours import grid_samples, plain_sunlight_hours, sun_path, sunlight_hours
from skypoint.samples.geometry import MeshBuilder, boxes
from skypoint.sky.clock import local_window
from skypoint.testing.surface_points import surface_points
from tolerances import (F32_REL, SUNHOURS_DAY_LENGTH_H, SUNHOURS_MEAN_VS_PLAIN_MIN, SUNHOURS_MEDIAN_VS_PLAIN_MIN,
                        SUNHOURS_SOUTH_WALL_H)

MINUTE = dt.timedelta(minutes=1)


@pytest.fixture(scope="module")
def block():
    """One 10 x 10 x 10 m box on nothing: its roof and walls see the whole sky on their side."""
    b = MeshBuilder()
    b.add(*boxes(np.array([[-5.0, -5.0, 0.0]]), np.array([[5.0, 5.0, 10.0]])), b.material("grey", (0.3, 0.3, 0.3)))
    scene = b.build("block")
    return ray_caster(scene)


#: A point on the roof (facing up) and one on the south wall (facing -y, grid north +y).
ROOF = (np.array([[0.0, 0.0, 10.0]], np.float32), np.array([[0.0, 0.0, 1.0]], np.float32))
SOUTH = (np.array([[0.0, -5.0, 5.0]], np.float32), np.array([[0.0, -1.0, 0.0]], np.float32))


def _day(date: dt.date, latitude: float, min_altitude: float = 0.0, longitude: float = 0.0):
    a, b = local_window(date, dt.timezone.utc)
    return sun_path(a, b, MINUTE, latitude, longitude, 0.0, min_altitude)


def _refraction_deg(apparent: float) -> float:
    """Bennett's refraction (deg) at an apparent altitude (deg), standard atmosphere."""
    return 1.0 / 60.0 / np.tan(np.radians(apparent + 7.31 / (apparent + 4.4)))


def _day_length_h(latitude: float, declination: float, apparent_altitude: float) -> float:
    """Hours the sun's centre is above an apparent altitude: cos H0 = (sin h - sin phi sin d) / (cos phi cos d)."""
    h = np.radians(apparent_altitude - _refraction_deg(apparent_altitude))
    phi, d = np.radians(latitude), np.radians(declination)
    c = (np.sin(h) - np.sin(phi) * np.sin(d)) / (np.cos(phi) * np.cos(d))
    return 24.0 if c < -1 else 0.0 if c > 1 else 2.0 * np.degrees(np.arccos(c)) / 15.0


@pytest.mark.parametrize("latitude,date,min_altitude", [(52.0, dt.date(2026, 3, 20), 10.0),
                                                        (52.0, dt.date(2026, 6, 21), 5.0),
                                                        (-33.9, dt.date(2026, 6, 21), 0.0),
                                                        (40.0, dt.date(2026, 12, 21), 15.0)])
def test_an_open_roof_gets_the_day_length_above_the_minimum_altitude(block, latitude, date, min_altitude):
    path = _day(date, latitude, min_altitude)
    noon = int(np.argmax(path.altitude))
    # the declination from the noon altitude, 90 - |lat - decl| (beyond the tropics the sun culminates on the
    # equator's side of the zenith)
    declination = latitude - np.sign(latitude) * (90.0 - path.altitude[noon])
    hours, stats = sunlight_hours(block, *ROOF, path)
    assert hours[0] == pytest.approx(path.day_hours, rel=F32_REL)      # float32 of whole minutes
    assert hours[0] == pytest.approx(_day_length_h(latitude, declination, min_altitude), abs=SUNHOURS_DAY_LENGTH_H)
    assert stats.rays < path.day_hours * 60 / 4       # the grid and its ends, not a ray a minute


def test_a_south_wall_gets_twelve_hours_at_the_equinox(block):
    hours, _ = sunlight_hours(block, *SOUTH, _day(dt.date(2026, 3, 20), 52.0))
    assert hours[0] == pytest.approx(12.0, abs=SUNHOURS_SOUTH_WALL_H)


def test_polar_night_gives_zero_and_midnight_sun_twenty_four_hours(block):
    night = _day(dt.date(2026, 12, 21), 80.0)
    assert not night.up.any()
    hours, stats = sunlight_hours(block, *ROOF, night)
    assert hours[0] == 0.0 and stats.rays == 0
    hours, _ = sunlight_hours(block, *ROOF, _day(dt.date(2026, 6, 21), 80.0))
    assert hours[0] == pytest.approx(24.0, rel=F32_REL)


def test_the_sampled_count_matches_a_plain_ray_every_minute(townscape):
    """Points over the whole townscape (roofs, walls, streets), Den Haag's latitude, the equinox and a
    summer day: the median difference within the issue's minute, the mean within a couple."""
    rays = ray_caster(townscape.scene)
    pos, nrm = surface_points(townscape.scene, 6000, seed=3)
    for date in (dt.date(2026, 3, 21), dt.date(2026, 6, 21)):
        path = _day(date, 52.08, longitude=4.31)
        sampled, stats = sunlight_hours(rays, pos, nrm, path, coarse=32, chunk_points=2500)
        plain = plain_sunlight_hours(rays, pos, nrm, path)
        diff_min = np.abs(sampled - plain) * 60.0
        assert np.median(diff_min) <= SUNHOURS_MEDIAN_VS_PLAIN_MIN
        assert diff_min.mean() <= SUNHOURS_MEAN_VS_PLAIN_MIN
        assert 0.05 < (plain > 0).mean() and (plain < path.day_hours - 1e-4).mean() > 0.05   # shadows and sun both
        assert stats.rays_per_point < 0.1 * np.count_nonzero(path.up)
        # a ray at every sample (coarse 1) is the plain count exactly
        every, _ = sunlight_hours(rays, pos[:500], nrm[:500], path, coarse=1)
        np.testing.assert_array_equal(every, plain[:500])
        # the fused Embree loop and the ray-buffer path cast the same rays and agree exactly
        buffered, stats_b = sunlight_hours(rays, pos, nrm, path, coarse=32, chunk_points=2500, fused=False)
        np.testing.assert_array_equal(buffered, sampled)
        assert stats_b.rays == stats.rays


def test_grid_samples_hold_each_runs_ends_and_every_coarse_sample():
    up = np.zeros(100, bool)
    up[5:40] = True
    up[70:71] = True
    k, last = grid_samples(up, 16)
    assert k.tolist() == [5, 16, 32, 39, 70]
    assert last.tolist() == [False, False, False, True, True]
