"""The tests run against the installed wheel (scripts/test.sh installs it and
sets SKYPOINT_TEST_INSTALLED=1), so a shader missing from the wheel fails here."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import skypoint

from helpers import REPO


def test_every_shader_file_is_package_data():
    shipped = {p.name for p in resources.files("skypoint.shaders").iterdir() if p.name.endswith(".glsl")}
    in_repo = {p.name for p in (REPO / "shaders").glob("*.glsl")}
    assert in_repo, "no shaders in the repository?"
    assert in_repo <= shipped, f"missing from the installed package: {sorted(in_repo - shipped)}"


def test_cli_is_inside_the_package():
    import skypoint.cli.main

    assert Path(skypoint.cli.main.__file__).parent.parent == Path(skypoint.__file__).parent or \
        Path(skypoint.cli.main.__file__).parent == REPO / "cli"


def test_running_from_the_installed_wheel():
    if os.environ.get("SKYPOINT_TEST_INSTALLED"):
        here = Path(skypoint.__file__).resolve()
        assert here.parent != REPO / "skypoint", f"tests imported the source tree ({here}), not the installed wheel"
        assert "site-packages" in here.parts, here
