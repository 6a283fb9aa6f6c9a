"""`skypoint sky`: the JSON contract, the summary and the dome plot."""
from __future__ import annotations

import json

import numpy as np
import pytest

from skypoint.cli.main import main

from helpers import REPO
from tolerances import ELEMENT_SUM_REL, F64_ABS, F64_REL, F64_SUM_REL

SAMPLES = REPO / "samples" / "skies"


def run_ok(capsys, *args: str) -> str:
    """main() returns normally (standalone_mode=False) on success."""
    main(["sky", *args])
    return capsys.readouterr().out


def test_json_contract(tmp_path, capsys):
    out = tmp_path / "sky.json"
    assert run_ok(capsys, str(SAMPLES / "clear_sun.toml"), "--elements", "300", "--json", str(out)) == ""
    doc = json.loads(out.read_text())
    assert set(doc) >= {"epsilon", "elements", "sun", "horizontal_illuminance"}
    assert abs(len(doc["elements"]) - 300) <= 3
    e = doc["elements"][0]
    assert set(e) >= {"direction", "solid_angle", "luminance", "bounds", "colour"}
    d = np.array([x["direction"] for x in doc["elements"]])
    w = np.array([x["solid_angle"] for x in doc["elements"]])
    lum = np.array([x["luminance"] for x in doc["elements"]])
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=F64_ABS)
    assert w.sum() == pytest.approx(2 * np.pi, rel=F64_SUM_REL)
    assert doc["horizontal_illuminance"] == pytest.approx(np.sum(lum * w * d[:, 2]), rel=F64_REL)
    assert doc["horizontal_illuminance"] == pytest.approx(15000.0, rel=ELEMENT_SUM_REL)
    assert doc["sun"]["direct_normal_illuminance"] == 75000.0
    sun = np.array(doc["sun"]["direction"])
    assert np.degrees(np.arcsin(sun[2])) == pytest.approx(40.0)
    assert doc["epsilon"] > 0


def test_json_epsilon_and_fixed_methods(tmp_path, capsys):
    out = tmp_path / "o.json"
    run_ok(capsys, str(SAMPLES / "overcast.toml"), "--epsilon", "100", "--json", str(out))
    doc = json.loads(out.read_text())
    assert doc["epsilon"] == 100.0 and doc["sun"] is None
    energy = [x["mean_luminance"] * x["solid_angle"] for x in doc["elements"]]
    assert max(energy) <= 100.0
    run_ok(capsys, str(SAMPLES / "overcast.toml"), "--method", "tregenza", "--json", str(out))
    doc = json.loads(out.read_text())
    assert len(doc["elements"]) == 145 and doc["epsilon"] is None


def test_summary(capsys):
    text = run_ok(capsys, str(SAMPLES / "location_time.toml"))
    assert "CIE type 12" in text and "elements:" in text and "sun: altitude" in text
    assert "horizontal sky illuminance: 18000 lx" in text


def test_plot_is_a_png_with_the_dome(tmp_path, capsys):
    png = tmp_path / "dome.png"
    run_ok(capsys, str(SAMPLES / "clear_sun.toml"), "--plot", str(png))
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(float)
    assert img.shape[0] > 400 and img.shape[1] > 400
    # the false colour has a bright (yellow-white) sun region and dark sky: a real image, not blank
    assert img.max() > 240 and img.min() < 30
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 1000


def test_unwritable_outputs_are_one_line_errors(tmp_path, capsys):
    target = str(tmp_path / "no" / "such" / "dir" / "x.json")
    with pytest.raises(SystemExit) as info:
        main(["sky", str(SAMPLES / "uniform.toml"), "--json", target])
    assert info.value.code == 2
    assert "cannot write the JSON" in capsys.readouterr().err
