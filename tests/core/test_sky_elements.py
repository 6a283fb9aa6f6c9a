"""Sky elements: solid angles, integrals against scipy, adaptivity round the
sun, target counts, epsilon bounds, fixed Tregenza/Reinhart splits."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from skypoint import defaults
from skypoint.constants import PAPER_ELEMENTS
from skypoint.errors import InputError
from skypoint.sky import make_sky, make_sun, split_sky
from skypoint.sky.types import angles_from_direction

from tolerances import SKY_ELEMENT_INTEGRAL_REL_TOL
from helpers import SUN_ALT, SUN_AZ, scipy_horizontal
from tolerances import F64_ABS, F64_REL, F64_SUM_REL, ZENITH_BRANCH_QUADRATURE_REL


def clear_sky(alt: float = 40.0, az: float = 150.0):
    return make_sky(12, horizontal_illuminance=15000.0, sun=make_sun(alt, az, 75000.0))


def horizontal_sum(e) -> float:
    return float(np.sum(e.luminance * e.solid_angle * e.directions[:, 2]))


@pytest.mark.parametrize("method", ["adaptive", "tregenza", "reinhart:2", "reinhart:4"])
def test_solid_angles_sum_to_two_pi(method):
    e = split_sky(clear_sky(), method=method)
    assert e.solid_angle.sum() == pytest.approx(2 * np.pi, rel=F64_SUM_REL)
    assert np.all(e.solid_angle > 0)


@pytest.mark.parametrize("t", list(range(1, 16)) + ["uniform"])
def test_horizontal_sum_matches_quadrature_for_every_type(t):
    sun = make_sun(SUN_ALT, SUN_AZ, 0.0)
    sky = make_sky(t, zenith_luminance=1.0, sun=sun)
    e = split_sky(sky, elements=PAPER_ELEMENTS)
    ref = math.pi if t == "uniform" else scipy_horizontal(t, math.radians(90 - SUN_ALT), math.radians(SUN_AZ))
    assert horizontal_sum(e) == pytest.approx(ref, rel=SKY_ELEMENT_INTEGRAL_REL_TOL)
    assert abs(len(e) - PAPER_ELEMENTS) <= 3


def test_uniform_sky_elements_give_pi_l():
    sky = make_sky("uniform", zenith_luminance=800.0)
    for method in ("adaptive", "tregenza", "reinhart:3"):
        assert horizontal_sum(split_sky(sky, method=method)) == pytest.approx(math.pi * 800.0, rel=F64_SUM_REL)


@pytest.mark.parametrize("n", [1, 10, 100, 471, 1000, 5000])
def test_target_count_is_met_within_three(n):
    """A cut adds 1 or 3 elements and the split stops at the count nearest N."""
    e = split_sky(clear_sky(), elements=n)
    assert abs(len(e) - n) <= 3 if n > 10 else abs(len(e) - n) <= 2


def test_every_element_is_below_epsilon_and_epsilon_reproduces_the_split():
    sky = clear_sky()
    a = split_sky(sky, elements=471)
    assert np.all(a.mean_luminance * a.solid_angle <= a.epsilon * (1 + 1e-12))
    b = split_sky(sky, epsilon=a.epsilon)
    assert len(b) == len(a)
    np.testing.assert_array_equal(a.bounds, b.bounds)
    c = split_sky(sky, epsilon=a.epsilon / 2)
    assert len(c) > len(a)
    assert np.all(c.mean_luminance * c.solid_angle <= a.epsilon / 2 * (1 + 1e-12))


def test_aureole_elements_meet_the_tighter_threshold():
    sky = clear_sky()
    e = split_sky(sky, elements=471)
    ang = np.degrees(np.arccos(np.clip(e.directions @ sky.sun.direction, -1, 1)))
    near = ang < 5.0
    tightening = defaults.SKY.circumsolar_tightening
    assert np.all(e.mean_luminance[near] * e.solid_angle[near] <= e.epsilon / tightening * (1 + 1e-9))


@pytest.mark.parametrize("alt", [10.0, 25.0, 40.0, 55.0, 70.0, 85.0])
def test_clear_sky_is_fine_around_the_sun(alt):
    """Elements within 8 deg of the sun are >= 4x smaller than the median one
    more than 40 deg away (solid angles are exact binary fractions, so 4x can be
    met exactly: 1e-9 relative slack)."""
    sky = clear_sky(alt)
    e = split_sky(sky, elements=471)
    ang = np.degrees(np.arccos(np.clip(e.directions @ sky.sun.direction, -1, 1)))
    near, far = e.solid_angle[ang < 8.0], e.solid_angle[ang > 40.0]
    assert near.size >= 4 and far.size >= 50
    assert np.median(far) >= 4.0 * near.max() * (1 - 1e-9)


def test_overcast_is_coarser_at_the_dim_horizon():
    e = split_sky(make_sky(1, zenith_luminance=1000.0), elements=471)
    z = np.degrees(np.arccos(e.directions[:, 2]))
    assert np.median(e.solid_angle[z > 70]) > np.median(e.solid_angle[z < 30])


def test_directions_are_luminance_weighted_and_inside_their_cells():
    sky = clear_sky()
    e = split_sky(sky, elements=300)
    np.testing.assert_allclose(np.linalg.norm(e.directions, axis=1), 1.0, atol=F64_ABS)
    z, a = angles_from_direction(e.directions)
    z0, z1, a0, a1 = e.bounds.T
    a = np.where(a < a0 - 1e-12, a + 2 * np.pi, a)
    assert np.all((z >= z0 - 1e-12) & (z <= z1 + 1e-12) & (a >= a0 - 1e-12) & (a <= a1 + 1e-12))
    # in the cell holding the sun the direction leans towards the sun from the centre
    zs, az_s = angles_from_direction(sky.sun.direction)
    k = int(np.flatnonzero((z0 <= zs) & (zs <= z1) & (a0 <= az_s) & (az_s <= a1))[0])
    mu_c = 0.5 * (np.cos(z0[k]) + np.cos(z1[k]))
    centre = np.array([np.sqrt(1 - mu_c**2) * np.sin((a0[k] + a1[k]) / 2),
                       np.sqrt(1 - mu_c**2) * np.cos((a0[k] + a1[k]) / 2), mu_c])
    assert e.directions[k] @ sky.sun.direction > centre @ sky.sun.direction


def test_unshadowed_lux_is_exact_for_planes_that_see_whole_elements():
    """n . (L w dw) summed over elements is the illuminance on any plane whose
    horizon runs along cell edges: a vertical south wall under the uniform sky
    gets pi L / 2. To quadrature accuracy: sin Z = sqrt(1 - mu^2) has a branch
    point at the zenith, so the cells touching it converge slower (~1e-6)."""
    e = split_sky(make_sky("uniform", zenith_luminance=100.0), elements=471)
    lux = e.unshadowed_lux(np.array([[0.0, -1.0, 0.0]])).sum()
    assert lux == pytest.approx(math.pi * 100.0 / 2, rel=ZENITH_BRANCH_QUADRATURE_REL)  # cells never straddle the E-W line


def test_fixed_split_counts_and_tregenza_layout():
    sky = make_sky(1, zenith_luminance=1.0)
    t = split_sky(sky, method="tregenza")
    assert len(t) == 145 and np.isnan(t.epsilon) and t.method == "tregenza"
    assert np.degrees(t.bounds[-1, 1]) == pytest.approx(6.0)          # the polar cap
    assert np.degrees(t.bounds[0, 3] - t.bounds[0, 2]) == pytest.approx(12.0)  # 30 in the first band
    centre = 0.5 * (t.bounds[0, 2] + t.bounds[0, 3]) % (2 * np.pi)
    assert centre == pytest.approx(0.0, abs=F64_ABS)                    # first patch centred on north
    for n in (2, 3):
        assert len(split_sky(sky, method=f"reinhart:{n}")) == 144 * n * n + 1


def test_sampling_defaults_come_from_the_file_then_the_paper():
    base = dict(zenith_luminance=1.0)
    assert abs(len(split_sky(make_sky(1, **base))) - PAPER_ELEMENTS) <= 3
    assert abs(len(split_sky(make_sky(1, default_elements=200, **base))) - 200) <= 3
    eps_sky = make_sky(1, default_epsilon=0.05, **base)
    e = split_sky(eps_sky)
    assert e.epsilon == 0.05 and np.all(e.mean_luminance * e.solid_angle <= 0.05)


def test_colour_and_sampling_inside_elements():
    sky = clear_sky()
    e = split_sky(sky, elements=100)
    np.testing.assert_allclose(e.colour @ [0.2126, 0.7152, 0.0722], 1.0, rtol=F64_REL)
    u = np.random.default_rng(0).uniform(size=(16, 1))
    d = e.sample_directions(u, u[::-1])
    assert d.shape == (16, len(e), 3)
    z = np.arccos(d[..., 2])
    assert np.all((z >= e.bounds[:, 0] - 1e-12) & (z <= e.bounds[:, 1] + 1e-12))


def test_bad_arguments():
    sky = clear_sky()
    for kwargs in ({"elements": 0}, {"elements": -5}, {"epsilon": 0.0}, {"epsilon": -1.0},
                   {"epsilon": float("nan")}, {"elements": 10, "epsilon": 1.0}, {"method": "reinhart:0"},
                   {"method": "healpix"}):
        with pytest.raises(InputError):
            split_sky(sky, **kwargs)
    with pytest.raises(InputError, match="more than"):
        split_sky(sky, epsilon=1e-6)


def test_sky_module_imports_no_gl():
    code = ("import sys; import skypoint.sky as s; "
            "sky = s.make_sky(12, zenith_luminance=1.0, sun=s.make_sun(30, 100, 1.0)); s.split_sky(sky); "
            "import skypoint.testing.radiance, skypoint.sky.report; "
            "print('moderngl' in sys.modules, 'open3d' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "False"]
