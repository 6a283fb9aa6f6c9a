"""Direct light plus one bounce against Radiance with the same grey albedos
(skypoint.testing.bounce_reference; rtrace_bounces traces the sky at -ab 2
and the sun at -ab 1, which is skypoint's one bounce of both).

Points: 240 the townscape's path sees, the street canyon's sensors and
points on its walls, floor and roofs, and walls, ground and roofs of a cut
of Den Haag. The bounds are the issue's (median 2 %, p95 10 %); the direct
light alone misses them by far (asserted too, so the check is not idle).
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from skypoint.scene import load_scene
from skypoint.sky import load_sky, sky_from_dict
from skypoint.testing.bounce_reference import city_points, compare_with_radiance, grey, path_points
from tolerances import BOUNCE_RADIANCE_MEDIAN_REL, BOUNCE_RADIANCE_P95_REL

REPO = Path(__file__).resolve().parents[2]
CITY = Path("/work/shared/data/cities/denhaag")
N_POINTS = 240


def clear_sky():
    return load_sky(str(REPO / "samples" / "skies" / "clear_sun.toml"))


def townscape():
    from skypoint.samples.townscape import townscape_sample

    s = townscape_sample()
    scene = grey(s.scene)
    return scene, sky_from_dict(tomllib.loads(s.sky_toml)), path_points(scene, s.path, N_POINTS)


def canyon():
    scene = grey(load_scene([str(REPO / "samples" / "canyon" / "scene.obj")]))
    sensors = np.load(REPO / "samples" / "canyon" / "sensors.npz")
    p, n, t = city_points(scene, N_POINTS - len(sensors["points"]), half_width=1e9)
    # no triangles: every point gathers its own rays (the path of illuminance's sensor points)
    return scene, clear_sky(), (np.concatenate([sensors["points"], p]), np.concatenate([sensors["normals"], n]),
                                None)


def den_haag():
    scene = grey(load_scene([str(CITY / "denhaag.obj"), str(CITY / "denhaag_terrain.obj")]))
    return scene, clear_sky(), city_points(scene, N_POINTS)


@pytest.mark.parametrize("case", [townscape, canyon, den_haag], ids=["townscape", "canyon", "denhaag"])
def test_one_bounce_matches_radiance(case, tmp_path):
    scene, sky, (p, n, t) = case()
    r = compare_with_radiance(scene, sky, p, n, 1, tmp_path, triangles=t)
    assert r["points"] >= 100
    assert r["median"] <= BOUNCE_RADIANCE_MEDIAN_REL
    assert r["p95"] <= BOUNCE_RADIANCE_P95_REL
    # the bounce is what closes the gap: the direct light alone is far off at the tail
    assert r["direct_p95"] > 3 * BOUNCE_RADIANCE_P95_REL
