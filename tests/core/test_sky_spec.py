"""Sky files: each bad input is one line naming the file (and line) and the
problem, with exit status 2 through the command line."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from skypoint.cli.main import main
from skypoint.errors import InputError
from skypoint.sky import load_sky, sky_from_dict

from helpers import REPO
from tolerances import F64_REL

GOOD = """\
[sky]
type = 12
horizontal_illuminance = 15000.0

[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = 75000.0
"""


def cli_error(capsys, *args: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(["sky", *args])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("skypoint: error: ") and "\n" not in err
    return err


def write(tmp_path, text: str, name: str = "sky.toml") -> str:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


# (sky file text, expected line or None, words the message must hold)
BAD = {
    "type_16": (GOOD.replace("type = 12", "type = 16"), 2, ["type", "1-15", "16"]),
    "type_0": (GOOD.replace("type = 12", "type = 0"), 2, ["type", "1-15"]),
    "type_name": (GOOD.replace("type = 12", 'type = "clear"'), 2, ["type", "uniform"]),
    "negative_luminance": ("[sky]\ntype = 1\nzenith_luminance = -5.0\n", 3, ["zenith_luminance", "positive"]),
    "zero_illuminance": (GOOD.replace("15000.0", "0.0"), 3, ["horizontal_illuminance", "positive"]),
    "both_scales": ("[sky]\ntype = 1\nzenith_luminance = 10.0\nhorizontal_illuminance = 5.0\n", 1,
                    ["exactly one", "both"]),
    "neither_scale": ("[sky]\ntype = 1\n", 1, ["exactly one", "neither"]),
    "altitude_91": (GOOD.replace("altitude = 40.0", "altitude = 91.0"), 6, ["altitude", "[-90, 90]", "91"]),
    "altitude_minus_100": (GOOD.replace("altitude = 40.0", "altitude = -100.0"), 6, ["altitude", "-100"]),
    "time_no_offset": (GOOD.replace("altitude = 40.0\nazimuth = 150.0",
                                    'latitude = 35.0\nlongitude = 139.0\ntime = "2024-07-01T12:00:00"'),
                       8, ["time", "offset"]),
    "time_no_offset_toml_datetime": (GOOD.replace("altitude = 40.0\nazimuth = 150.0",
                                                  "latitude = 35.0\nlongitude = 139.0\ntime = 2024-07-01T12:00:00"),
                                     8, ["time", "offset"]),
    "epsilon_zero": (GOOD + "\n[sampling]\nepsilon = 0.0\n", 11, ["epsilon", "positive"]),
    "epsilon_negative": (GOOD + "\n[sampling]\nepsilon = -1.0\n", 11, ["epsilon", "positive"]),
    "elements_zero": (GOOD + "\n[sampling]\nelements = 0\n", 11, ["elements", ">= 1"]),
    "unknown_key": (GOOD.replace("azimuth = 150.0", "azimuth = 150.0\nazimuht = 3.0"), 8,
                    ["unknown key 'azimuht'", "valid keys", "altitude", "direct_normal_illuminance"]),
    "unknown_table": (GOOD + "\n[ground]\nalbedo = 0.2\n", 10, ["unknown table [ground]", "[sky]", "[sampling]"]),
    "sun_needed": ("[sky]\ntype = 12\nzenith_luminance = 100.0\n", 2, ["relative to the sun", "[sun]"]),
    "sun_below_for_clear": (GOOD.replace("altitude = 40.0", "altitude = -5.0"), 5, ["below the horizon", "type 12"]),
    "dni_missing": (GOOD.replace("direct_normal_illuminance = 75000.0\n", ""), 5, ["direct_normal_illuminance"]),
    "dni_negative": (GOOD.replace("75000.0", "-1.0"), 8, ["direct_normal_illuminance"]),
    "sun_both_ways": (GOOD.replace("azimuth = 150.0", "azimuth = 150.0\nlatitude = 3.0"), 5, ["either", "not both"]),
    "colour_bad": (GOOD.replace("type = 12", "type = 12\ncolour = [1, 2]"), 3, ["colour", "[r, g, b]"]),
    "toml_syntax": ("[sky]\ntype = 12\nzenith_luminance = = 3\n", 3, ["malformed TOML"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_sky_file_is_one_line_with_file_line_and_problem(tmp_path, capsys, case):
    text, line, words = BAD[case]
    path = write(tmp_path, text)
    err = cli_error(capsys, path)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert where in err, err
    for w in words:
        assert w in err, (w, err)
    with pytest.raises(InputError) as info:
        load_sky(path)
    assert info.value.path == path and info.value.line == line


def test_missing_file(tmp_path, capsys):
    path = str(tmp_path / "nowhere.toml")
    err = cli_error(capsys, path)
    assert f"{path}: sky file not found" in err


def test_cli_epsilon_and_elements_arguments_are_checked(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    assert "epsilon must be a positive" in cli_error(capsys, path, "--epsilon", "0")
    assert "epsilon must be a positive" in cli_error(capsys, path, "--epsilon", "-3")
    assert "integer >= 1" in cli_error(capsys, path, "--elements", "0")
    assert "not both" in cli_error(capsys, path, "--elements", "10", "--epsilon", "5")
    assert "unknown sky split method 'grid'" in cli_error(capsys, path, "--method", "grid")


def test_exit_status_from_a_real_process(tmp_path):
    path = write(tmp_path, GOOD.replace("type = 12", "type = 16"))
    res = subprocess.run([sys.executable, "-m", "skypoint", "sky", path], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip() == (f"skypoint: error: {path}:2: [sky] type must be a CIE standard sky 1-15 "
                                  'or "uniform", got 16')


def test_good_files_and_their_sampling(tmp_path):
    sky = load_sky(write(tmp_path, GOOD + "\n[sampling]\nelements = 200\n"))
    assert (sky.type, sky.default_elements, sky.default_epsilon) == (12, 200, None)
    assert sky.horizontal_illuminance == pytest.approx(15000.0, rel=F64_REL)
    assert sky.source == str(tmp_path / "sky.toml")
    same = sky_from_dict({"sky": {"type": 12, "horizontal_illuminance": 15000.0},
                          "sun": {"altitude": 40.0, "azimuth": 150.0, "direct_normal_illuminance": 75000.0}})
    assert same.fingerprint() == sky.fingerprint()
    uniform = load_sky(write(tmp_path, '[sky]\ntype = "uniform"\nzenith_luminance = 5.0\n', "u.toml"))
    assert uniform.type == "uniform" and uniform.sun is None


def test_sky_from_dict_errors_name_the_path():
    with pytest.raises(InputError) as info:
        sky_from_dict({"sky": {"type": 99, "zenith_luminance": 1.0}}, path="db:colouring 3")
    assert str(info.value).startswith("db:colouring 3: [sky] type")


def test_samples_folder_sky_files_load():
    folder = REPO / "samples" / "skies"
    files = sorted(folder.glob("*.toml"))
    assert len(files) >= 4
    from skypoint.sky.place import ScenePlace

    from helpers import sun_needs_a_place

    def place(f):   # a sky giving only the sun's time takes the place from a scene in a CRS (here Den Haag's)
        return ScenePlace((78682.0, 457939.0, 2.0), "EPSG:7415") if sun_needs_a_place(f) else None

    kinds = {load_sky(f, place=place(f)).type for f in files}
    assert {1, 12, "uniform"} <= kinds
