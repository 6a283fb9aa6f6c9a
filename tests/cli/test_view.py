"""`skypoint view`: PyVista offscreen screenshot of the points by a field, and bad input."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory) -> Path:
    return make_tiny_db(tmp_path_factory.mktemp("tinyview"))


def test_screenshot_by_sun_lux_shows_the_points_and_a_scalar_bar(tiny_db, tmp_path):
    from PIL import Image

    out = tmp_path / "v.png"
    r = skypoint("view", str(tiny_db), "--by", "sun_lux", "--screenshot", str(out))
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (768, 1024, 3)
    # viridis colours the points: some pixels far from the white background and from grey
    coloured = (np.abs(img - 255).sum(-1) > 60) & (np.ptp(img, axis=-1) > 40)
    assert coloured.mean() > 0.005
    assert [p.name for p in tmp_path.iterdir()] == ["v.png"]


def test_view_data_by_frame_needs_no_colouring(tiny_db):
    from skypoint.db import open_database
    from skypoint.render.view import load_view_data

    d = load_view_data(tiny_db, "frame")
    with open_database(tiny_db) as db:
        assert len(d["values"]) == db.n_points and d["eyes"].shape == (db.camera_path().n_frames, 3)
    assert set(np.unique(d["values"])) <= set(range(6))


def test_unknown_field_and_unwritable_screenshot_are_one_line(tiny_db, tmp_path):
    r = skypoint("view", str(tiny_db), "--by", "colour", "--screenshot", str(tmp_path / "a.png"))
    assert r.returncode == 2 and "unknown field 'colour'" in r.stderr
    r = skypoint("view", str(tiny_db), "--by", "frame", "--screenshot", str(tmp_path / "no" / "a.png"))
    assert r.returncode == 2 and "cannot write" in r.stderr and str(tmp_path / "no" / "a.png") in r.stderr
