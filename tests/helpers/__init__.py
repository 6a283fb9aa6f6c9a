"""What the tests share (no test module imports another): the repository and
city-model paths, the `python -m skypoint` runner and the tiny database of the
CLI tests, random stored point columns, the CIE sky's scipy reference, and small analytic scenes for the
illuminance tests."""
from helpers.cli import make_tiny_db, skypoint
from helpers.db import fake_columns
from helpers.paths import CITIES, REPO
from helpers.scenes import (BOX_FACES, box, canyon, canyon_end_error, corner_view_factor, far_triangle, ground, merge,
                            roof_with_opening)
from helpers.sky import SUN_ALT, SUN_AZ, scalar_relative, scipy_horizontal, sun_needs_a_place

__all__ = ["BOX_FACES", "CITIES", "REPO", "SUN_ALT", "SUN_AZ", "box", "canyon", "canyon_end_error", "corner_view_factor",
           "fake_columns", "far_triangle", "ground", "make_tiny_db", "merge", "roof_with_opening", "scalar_relative",
           "scipy_horizontal", "skypoint", "sun_needs_a_place"]
