"""The committed samples run as documented (samples/README.md)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from helpers import REPO
from tolerances import CANYON_SAMPLE_REL

SAMPLES = REPO / "samples"


def skypoint(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("sky", sorted(p.name for p in (SAMPLES / "skies").glob("*.toml")))
def test_sample_skies_load(sky, tmp_path):
    """Each sample sky loads; one that gives only the sun's time takes the place from a scene in a CRS."""
    from helpers import sun_needs_a_place
    from helpers.cityfiles import write_cityjson

    placed = sun_needs_a_place(SAMPLES / "skies" / sky)
    scene = ["--scene", str(write_cityjson(tmp_path / "box.city.json"))] if placed else []
    res = skypoint("sky", str(SAMPLES / "skies" / sky), "--json", str(tmp_path / "s.json"), *scene)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "s.json").stat().st_size > 100


def test_canyon_generator_matches_the_committed_sample(tmp_path):
    subprocess.run([sys.executable, str(SAMPLES / "make_canyon.py"), str(tmp_path)], check=True)
    assert (tmp_path / "scene.obj").read_text() == (SAMPLES / "canyon" / "scene.obj").read_text()
    a, b = np.load(tmp_path / "sensors.npz"), np.load(SAMPLES / "canyon" / "sensors.npz")
    np.testing.assert_array_equal(a["points"], b["points"])


def test_canyon_floor_centre_sees_its_view_factor(tmp_path):
    """W = H = 10 m: the floor centre sees W / sqrt(W^2 + 4 H^2) = 0.4472 of the uniform sky.
    16 jittered samples per element keep the Monte-Carlo error under 1 % (the light tests
    measure it); 2 % allows for the 400 m length (under 0.1 %) and the sensor's 1 cm height."""
    res = skypoint("illuminance", str(SAMPLES / "canyon" / "scene.obj"), "--sky", str(SAMPLES / "skies" / "uniform.toml"),
                   "--points", str(SAMPLES / "canyon" / "sensors.npz"), "--out", str(tmp_path / "lux.npz"),
                   "--samples", "16", "--backend", "raycast")
    assert res.returncode == 0, res.stderr
    lux = np.load(tmp_path / "lux.npz")["sky_lux"]
    pts = np.load(SAMPLES / "canyon" / "sensors.npz")["points"]
    centre = int(np.argmin(np.abs(pts[:, 0]) + np.abs(pts[:, 2] - 0.01)))
    np.testing.assert_allclose(lux[centre], np.pi * 1000.0 * 10 / np.sqrt(10**2 + 4 * 10**2), rtol=CANYON_SAMPLE_REL)
    # the floor is brightest at its centre; the wall is brightest at its top
    assert lux[centre] >= lux[:11].max() * 0.97
    assert lux[20] > lux[11]
