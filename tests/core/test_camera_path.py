"""Camera paths: interpolation, matrices, pixel rays, validation errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from skypoint.camera.path import interpolate, load_path, make_path
from skypoint.errors import InputError

from tolerances import F64_ABS, F64_REL, F64_TRANSFORM_ABS

BASE = {"resolution": [64, 48], "fov_y": 60.0, "near": 0.1, "far": 100.0, "fps": 24}


def write(tmp_path, data, name="path.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


def test_keyframes_catmull_rom_passes_through_keys(tmp_path):
    keys = [{"eye": [0, 0, 2], "target": [0, 10, 2]}, {"eye": [10, 0, 2], "target": [10, 10, 2]},
            {"eye": [20, 5, 3], "target": [20, 15, 3]}]
    p = load_path(write(tmp_path, {**BASE, "keyframes": keys, "frames": 5}))
    assert p.n_frames == 5
    np.testing.assert_allclose(p.eyes[[0, 2, 4]], [k["eye"] for k in keys], atol=F64_ABS)
    lin = load_path(write(tmp_path, {**BASE, "keyframes": keys, "frames": 5, "interpolation": "linear"}))
    np.testing.assert_allclose(lin.eyes[1], [5, 0, 2])


def test_catmull_rom_is_smooth():
    keys = np.array([[0, 0, 0], [1, 2, 0], [3, 3, 0], [4, 1, 0]], float)
    pts = interpolate(keys, 301, "catmull-rom")
    v = np.diff(pts, axis=0)
    # C1: no kink larger than the curvature allows between neighbouring steps
    cos = np.sum(v[1:] * v[:-1], axis=1) / np.linalg.norm(v[1:], axis=1) / np.linalg.norm(v[:-1], axis=1)
    assert cos.min() > 0.99


def test_matrices_and_pixel_rays():
    p = make_path([[1, 2, 3]], [[1, 12, 3]], resolution=(64, 48), fov_y=60.0)
    view = p.view_matrix(0)
    np.testing.assert_allclose(view @ [1, 2, 3, 1], [0, 0, 0, 1], atol=F64_ABS)
    np.testing.assert_allclose(view @ [1, 12, 3, 1], [0, 0, -10, 1], atol=F64_ABS)  # ahead is -z
    clip = p.view_projection(0) @ [1, 12, 3, 1]
    np.testing.assert_allclose(clip[:2] / clip[3], [0, 0], atol=F64_ABS)
    d = p.pixel_directions(0)
    assert d.shape == (48, 64, 3)
    # a pixel ray projects back onto that pixel's centre
    r, c = 5, 50
    x = p.eyes[0] + 7.0 * d[r, c]
    ndc = p.view_projection(0) @ np.append(x, 1.0)
    ndc = ndc[:3] / ndc[3]
    np.testing.assert_allclose([(ndc[0] + 1) / 2 * 64 - 0.5, (1 - ndc[1]) / 2 * 48 - 0.5], [c, r], atol=F64_TRANSFORM_ABS)
    # top row looks up (z grows), left column looks west (-x) when facing north
    assert d[0, 32, 2] > 0 and d[24, 0, 0] < 0


def test_looking_straight_down_is_defined():
    p = make_path([[0, 0, 100]], [[0, 0, 0]])
    assert np.all(np.isfinite(p.view_matrix(0)))


@pytest.mark.parametrize("data, message", [
    ({**BASE, "keyframes": [{"eye": [0, 0, 0], "target": [1, 0, 0]}], "frames": 3}, "at least 2 keyframes"),
    ({**BASE, "cameras": [{"eye": [0, 0, 0], "target": [0, 0, 0]}]}, "zero-length view direction"),
    ({**BASE, "resolution": [0, 10], "cameras": [{"eye": [0, 0, 0], "target": [1, 0, 0]}]}, "'resolution' must be positive"),
    ({**BASE, "fov_y": 180, "cameras": [{"eye": [0, 0, 0], "target": [1, 0, 0]}]}, "'fov_y' must be < 180"),
    ({**BASE, "fov_y": 0, "cameras": [{"eye": [0, 0, 0], "target": [1, 0, 0]}]}, "'fov_y' must be > 0"),
    ({**BASE, "speed": 3, "cameras": []}, "unknown key 'speed' in the camera path; valid keys: resolution, fov_y"),
    ({**BASE, "cameras": [{"eye": [0, 0, 0], "target": [1, 0, 0], "up": [0, 0, 1]}]}, "unknown key 'up' in cameras\\[0\\]"),
    ({**BASE, "keyframes": [{"eye": [0, 0, 0], "target": [1, 0, 0]}] * 2, "frames": 3, "interpolation": "cubic"}, "unknown interpolation 'cubic'"),
    ({**BASE, "far": 0.05, "cameras": [{"eye": [0, 0, 0], "target": [1, 0, 0]}]}, "'far'"),
    ({"fov_y": 60}, "unknown key|missing 'resolution'"),
])
def test_bad_paths(tmp_path, data, message):
    with pytest.raises(InputError, match=message) as exc:
        load_path(write(tmp_path, data))
    assert str(tmp_path / "path.json") in str(exc.value)


def test_malformed_json_names_line(tmp_path):
    p = write(tmp_path, '{\n "resolution": [64, 48],\n "fov_y": ,\n}')
    with pytest.raises(InputError, match="malformed JSON") as exc:
        load_path(p)
    assert exc.value.line == 3


def test_centre_pixel_solid_angle():
    """A 60-degree, 512-pixel-high square view: (2 tan 30 / 512)^2 sr (the paper's pixel)."""
    p = make_path([[0, 0, 0]], [[0, 1, 0]], resolution=(512, 512), fov_y=60.0)
    np.testing.assert_allclose(p.centre_pixel_solid_angle, (2 * np.tan(np.radians(30)) / 512) ** 2, rtol=F64_REL)
