"""One home for tolerances and defaults (STYLE: trimesh keeps them in one
documented place). Each value says where it comes from; tests import them."""
from __future__ import annotations

#: Albedo of a triangle whose material gives none: a mid grey, close to the
#: 0.2-0.3 of weathered concrete and asphalt used in daylighting studies.
DEFAULT_ALBEDO: tuple[float, float, float] = (0.35, 0.35, 0.35)

#: Triangles with area below this (m^2) are degenerate and dropped on load:
#: 1e-10 m^2 is far under the 1 mm vertex grid of the city models (1e-6 m^2).
DEGENERATE_AREA_M2: float = 1e-10

#: Number of sky elements the paper used in its experiments (section 5).
PAPER_ELEMENTS: int = 471

#: Resolution and frame count of the paper's animation experiment.
PAPER_RESOLUTION: tuple[int, int] = (512, 512)
PAPER_FRAMES: int = 30

#: Luminous efficacy Radiance uses to read radiance as luminance (lm/W).
RADIANCE_EFFICACY: float = 179.0

#: Solid angle of the sun's disk (sr): radius 0.2666 deg (mean), pi*r^2.
SUN_SOLID_ANGLE_SR: float = 6.8e-5
