"""skypoint's sky against Radiance (rtrace -I on the same sky written as a
glow with the CIE formula in a .cal file, and the sun as a light source)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from skypoint.sky import make_sky, make_sun
from skypoint.testing.radiance import rtrace_illuminance, write_black_mesh, write_radiance_sky
from tolerances import RADIANCE_SKY_REL_TOL, RADIANCE_SUN_REL_TOL

UP = np.array([[0.0, 0.0, 1.0]])
ORIGIN = np.zeros((1, 3))


@pytest.mark.parametrize("t", [1, 5, 12, "uniform"])
def test_unobstructed_horizontal_point_matches(t):
    sun = make_sun(35.0, 200.0, 0.0) if t == 12 else None
    sky = make_sky(t, horizontal_illuminance=12000.0, sun=sun)
    lux = rtrace_illuminance(sky, ORIGIN, UP)[0]
    assert lux == pytest.approx(sky.horizontal_illuminance, rel=RADIANCE_SKY_REL_TOL)


@pytest.mark.parametrize("alt", [15.0, 60.0])
def test_sun_gives_dni_sin_altitude(alt):
    sky = make_sky(1, zenith_luminance=1e-9, sun=make_sun(alt, 120.0, 80000.0))
    lux = rtrace_illuminance(sky, np.zeros((2, 3)), np.vstack([UP, sky.sun.direction]))
    assert lux[0] == pytest.approx(80000.0 * math.sin(math.radians(alt)), rel=RADIANCE_SUN_REL_TOL)
    assert lux[1] == pytest.approx(80000.0, rel=RADIANCE_SUN_REL_TOL)


def test_extra_black_geometry_casts_sky_shadow(tmp_path):
    """Floor centre of a long black street canyon under a uniform sky gets
    pi L W / sqrt(W^2 + 4 H^2) (the canyon's sky view factor, DESIGN.md).
    Walls 400 W long: the open ends add < 0.1 %."""
    w, h, length = 10.0, 10.0, 4000.0
    v = np.array([[-w / 2, -length / 2, 0], [-w / 2, length / 2, 0], [-w / 2, length / 2, h], [-w / 2, -length / 2, h],
                  [w / 2, -length / 2, 0], [w / 2, length / 2, 0], [w / 2, length / 2, h], [w / 2, -length / 2, h]])
    tris = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6]])
    mesh = write_black_mesh(v, tris, tmp_path / "canyon.rad")
    sky = make_sky("uniform", zenith_luminance=1000.0)
    lux = rtrace_illuminance(sky, ORIGIN, UP, octree_extra_files=[mesh])[0]
    expected = math.pi * 1000.0 * w / math.sqrt(w * w + 4 * h * h)
    assert lux == pytest.approx(expected, rel=RADIANCE_SKY_REL_TOL)


def test_scene_files_are_written(tmp_path):
    sky = make_sky(12, horizontal_illuminance=10000.0, sun=make_sun(30.0, 90.0, 50000.0))
    files = write_radiance_sky(sky, tmp_path)
    text = files["rad"].read_text()
    assert "brightfunc skyfunc" in text and "glow sky_glow" in text and "light solar" in text
    assert "gensky" not in text
    assert files["cal"].read_text().count("skybright") == 1
    night = make_sky(1, zenith_luminance=10.0, sun=make_sun(-10.0, 90.0, 50000.0))
    assert "light solar" not in write_radiance_sky(night, tmp_path / "night")["rad"].read_text()
