"""The tests run against the installed wheel (scripts/test.sh installs it and
sets SKYPOINT_TEST_INSTALLED=1), so a shader missing from the wheel fails here."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import pytest

import skypoint

from helpers import REPO


def test_every_shader_file_is_package_data():
    shipped = {p.name for p in resources.files("skypoint.shaders").iterdir() if p.name.endswith(".glsl")}
    in_repo = {p.name for p in (REPO / "shaders").glob("*.glsl")}
    assert in_repo, "no shaders in the repository?"
    assert in_repo <= shipped, f"missing from the installed package: {sorted(in_repo - shipped)}"


def test_cli_is_inside_the_package():
    """Installed: skypoint/cli/ in the wheel; from the source tree (editable): the folder cli/."""
    import skypoint.cli.main

    cli = Path(skypoint.cli.main.__file__).resolve().parent
    if os.environ.get("SKYPOINT_TEST_INSTALLED"):
        assert cli == Path(skypoint.__file__).resolve().parent / "cli", cli
    else:
        assert cli == REPO / "cli", cli


def test_running_from_the_installed_wheel():
    if not os.environ.get("SKYPOINT_TEST_INSTALLED"):
        pytest.skip("SKYPOINT_TEST_INSTALLED is unset: run scripts/test.sh to test the installed wheel")
    here = Path(skypoint.__file__).resolve()
    assert here.parent != REPO / "skypoint", f"tests imported the source tree ({here}), not the installed wheel"
    assert "site-packages" in here.parts, here
