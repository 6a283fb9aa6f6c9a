"""Colours: linear Rec.709 with luminance 1; bluish skies, warm low suns."""
from __future__ import annotations

import numpy as np
import pytest

from skypoint.sky import make_sky, make_sun, sky_from_dict
from skypoint.constants import REC709_LUMA
from skypoint.sky.colour import daylight_xy, planckian_xy, xy_to_rgb

from tolerances import DAYLIGHT_LOCUS_XY_ABS, F64_REL, PLANCKIAN_SPLINE_XY_ABS, XY_4_DECIMALS_RGB_ABS

GOOD_SUN = {"altitude": 40.0, "azimuth": 150.0, "direct_normal_illuminance": 75000.0}


def test_d65_is_white():
    """The daylight locus at 6504 K is D65 (0.3127, 0.3290), Rec.709's white."""
    x, y = daylight_xy(6504.0)
    assert (x, y) == pytest.approx((0.3127, 0.3290), abs=DAYLIGHT_LOCUS_XY_ABS)
    np.testing.assert_allclose(xy_to_rgb(0.3127, 0.3290), 1.0, atol=XY_4_DECIMALS_RGB_ABS)  # xy to 4 decimals


def test_planckian_locus_reference_points():
    """CIE 15: Illuminant A (2856 K) x, y = 0.4476, 0.4074; Kim et al.'s cubic
    spline is a fit good to ~1e-3 in x and y."""
    assert planckian_xy(2856.0) == pytest.approx((0.4476, 0.4074), abs=PLANCKIAN_SPLINE_XY_ABS)


@pytest.mark.parametrize("t", [1, 7, 12, 15, "uniform"])
def test_default_sky_colour_has_luminance_one(t):
    sky = make_sky(t, zenith_luminance=1.0, sun=make_sun(30.0, 180.0, 0.0))
    rgb = sky.colour(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))
    assert rgb.shape == (2, 3)
    np.testing.assert_allclose(rgb @ REC709_LUMA, 1.0, rtol=F64_REL)


def test_clear_sky_is_blue_and_bluer_than_overcast():
    clear = make_sky(12, zenith_luminance=1.0, sun=make_sun(30.0, 180.0, 0.0)).sky_colour
    overcast = make_sky(1, zenith_luminance=1.0).sky_colour
    assert clear[2] > 1.3 * clear[0]
    assert clear[2] / clear[0] > overcast[2] / overcast[0] > 1.0


def test_sun_is_warmer_when_low():
    low, high = make_sun(3.0, 90.0, 1.0).colour, make_sun(60.0, 90.0, 1.0).colour
    for c in (low, high):
        assert c @ REC709_LUMA == pytest.approx(1.0, rel=F64_REL)
    assert low[0] / low[2] > high[0] / high[2] > 1.0


def test_colours_from_the_file_are_normalised_to_luminance_one():
    sky = sky_from_dict({"sky": {"type": 12, "zenith_luminance": 10.0, "colour": [0.5, 0.6, 1.0]},
                         "sun": {**GOOD_SUN, "colour": [2.0, 2.0, 1.5]}})
    np.testing.assert_allclose(sky.sky_colour, np.array([0.5, 0.6, 1.0]) / (np.array([0.5, 0.6, 1.0]) @ REC709_LUMA))
    assert sky.sun.colour @ REC709_LUMA == pytest.approx(1.0)
    assert sky.sun.colour[0] / sky.sun.colour[2] == pytest.approx(2.0 / 1.5)
