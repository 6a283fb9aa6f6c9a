"""CIE sky luminance: the formula's fixed points and its hemisphere integrals
against scipy quadrature (an independent integrator)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from skypoint.sky import make_sky, make_sun
from skypoint.sky.types import direction_from_angles

from helpers import SUN_ALT, SUN_AZ, scalar_relative, scipy_horizontal
from tolerances import F64_REL, QUOTED_THREE_FIGURES_ABS, SCIPY_QUADRATURE_REL


def sun():
    return make_sun(SUN_ALT, SUN_AZ, 0.0)


@pytest.mark.parametrize("t", range(1, 16))
def test_luminance_matches_the_formula_and_the_zenith(t):
    sky = make_sky(t, zenith_luminance=1000.0, sun=sun())
    rng = np.random.default_rng(t)
    z = rng.uniform(0, np.pi / 2, 50)
    a = rng.uniform(0, 2 * np.pi, 50)
    got = sky.luminance(direction_from_angles(z, a))
    zs, az_s = math.radians(90 - SUN_ALT), math.radians(SUN_AZ)
    want = [1000.0 * scalar_relative(t, zi, ai, zs, az_s) for zi, ai in zip(z, a)]
    np.testing.assert_allclose(got, want, rtol=F64_REL)
    assert sky.luminance(np.array([[0.0, 0.0, 1.0]]))[0] == pytest.approx(1000.0, rel=F64_REL)


@pytest.mark.parametrize("t", range(1, 16))
def test_horizontal_illuminance_matches_scipy(t):
    sky = make_sky(t, zenith_luminance=1.0, sun=sun())
    ref = scipy_horizontal(t, math.radians(90 - SUN_ALT), math.radians(SUN_AZ))
    assert sky.horizontal_illuminance == pytest.approx(ref, rel=SCIPY_QUADRATURE_REL)


def test_below_horizon_is_dark_and_horizon_gradation_is_one():
    sky = make_sky(1, zenith_luminance=3000.0)
    below = direction_from_angles(np.radians([91.0, 120.0, 180.0]), np.zeros(3))
    assert np.all(sky.luminance(below) == 0.0)
    horizon = sky.luminance(np.array([[1.0, 0.0, 0.0]]))[0]
    assert horizon == pytest.approx(3000.0 / (1 + 4 * math.exp(-0.7)), rel=F64_REL)


def test_uniform_sky_gives_pi_l():
    sky = make_sky("uniform", zenith_luminance=1234.0)
    assert sky.horizontal_illuminance == pytest.approx(math.pi * 1234.0, rel=F64_REL)
    d = direction_from_angles(np.array([0.1, 1.0, 1.5]), np.array([0.0, 2.0, 4.0]))
    np.testing.assert_array_equal(sky.luminance(d), 1234.0)


def test_type_1_is_close_to_the_traditional_overcast_seven_ninths():
    """The CIE type 1 gradation differs pointwise from Moon & Spencer's
    (1 + 2 cos Z)/3 by up to 20 % (near Z = 80 deg), but the errors have both
    signs and nearly cancel in the integral: the exact CIE value is 0.249 %
    above 7/9 * pi. 0.5 % is twice that, far under the 20 % pointwise bound."""
    exact = scipy_horizontal(1, 0.5, 0.0)
    assert exact / (7 / 9 * math.pi) - 1 == pytest.approx(0.00249, abs=QUOTED_THREE_FIGURES_ABS)
    sky = make_sky(1, zenith_luminance=1.0)
    assert abs(sky.horizontal_illuminance / (7 / 9 * math.pi) - 1) < 0.005


def test_scaling_by_horizontal_illuminance_inverts_zenith_scaling():
    a = make_sky(12, zenith_luminance=2000.0, sun=sun())
    b = make_sky(12, horizontal_illuminance=a.horizontal_illuminance, sun=sun())
    assert b.zenith_luminance == pytest.approx(2000.0, rel=F64_REL)


def test_sun_independent_types_ignore_the_sun():
    d = direction_from_angles(np.array([0.3, 1.2]), np.array([1.0, 5.0]))
    for t in (1, 3, 5):
        with_sun = make_sky(t, zenith_luminance=1.0, sun=sun()).luminance(d)
        without = make_sky(t, zenith_luminance=1.0).luminance(d)
        np.testing.assert_array_equal(with_sun, without)


def test_fingerprint_is_stable_and_physical():
    a = make_sky(12, zenith_luminance=2000.0, sun=make_sun(40, 150, 70000), default_elements=100)
    b = make_sky(12, zenith_luminance=2000.0, sun=make_sun(40, 150, 70000), default_elements=471,
                 source="elsewhere.toml")
    c = make_sky(12, zenith_luminance=2000.0, sun=make_sun(40, 151, 70000))
    assert a.fingerprint() == b.fingerprint()
    assert a.fingerprint() != c.fingerprint()
    assert len(a.fingerprint()) == 16
