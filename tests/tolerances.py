"""Tolerances of the tests, each with its reason."""
from __future__ import annotations

# Bounds moved from skypoint/defaults.py

#: Solar position against published reference values (issue 3): NREL SPA
#: claims +-0.0003 deg, NOAA's spreadsheet ~0.0167 deg.
SOLAR_POSITION_TOL_DEG: float = 0.02

#: Sum of L cos(Z) dw over ~471 sky elements against a fine quadrature: each
#: cell is integrated far more finely than this (6x6 Gauss-Legendre nodes).
SKY_ELEMENT_INTEGRAL_REL_TOL: float = 1e-3

#: Radiance rtrace against skypoint at an unobstructed horizontal point. Sky:
#: -ad 8192 stratified samples, ~1/sqrt(8192) = 1.1 % noise raised by the
#: circumsolar peak, so 2 %. Sun: one deterministic source ray, only the
#: disk's solid-angle and cosine rounding remain, so 1 %.
RADIANCE_SKY_REL_TOL: float = 0.02
RADIANCE_SUN_REL_TOL: float = 0.01

#: An exported frame against a direct render of the mesh (issue 6): mean
#: absolute 8-bit difference after the common tone map, and the share of
#: pixels where the mesh is but no point was drawn.
EXPORT_MEAN_ABS_TOL_8BIT: float = 2.0
EXPORT_HOLE_FRACTION_TOL: float = 0.005

#: Regression bounds, not targets: the point renderer against the ID-buffer
#: reference on the townscape's acquisition frames, above
#: EXPORT_MEAN_ABS_TOL_8BIT because near surfels overhang their silhouettes.
POINT_FRAME_MEAN_ABS_REGRESSION_8BIT: float = 3.0
#: ... and on frames drawing points acquired far back along the path at a low
#: resolution (tests/test_export.py), where grazing surfels are longest.
EXPORT_LATER_FRAME_REGRESSION_8BIT: float = 7.5

#: The analytic illuminance checks: the canyon's view factor is exact for an
#: infinite canyon and the finite one is long enough for < 0.1 % error, so
#: 1 % is the sampling budget.
ILLUMINANCE_ANALYTIC_REL_TOL: float = 0.01
