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

# --- point renderer (issue 6) ------------------------------------------------

#: Points whose view depth is within this fraction of a pixel's nearest depth
#: are averaged into it (Schuetz et al. 2021 use ~1 %): it blends the points of
#: one surface (anti-aliasing) but not a wall and what lies 1 % behind it.
POINT_DEPTH_TOLERANCE: float = 0.01

#: Splat side (px) = round(SPLAT_SCALE * sqrt(footprint) * focal_px / depth).
#: A point acquired at pixel spacing has sqrt(footprint)*focal/depth >= 1 on
#: its own frame, so 1.0 gives 1-px splats on the path and grows them as the
#: viewer approaches; the resolve pass fills the remaining 1-2 px cracks.
SPLAT_SCALE: float = 1.0

#: Largest splat side (px) the compute rasteriser writes (cost grows with its
#: square); beyond it, off the path, splats stay 8 px and may leave holes.
MAX_SPLAT_PX: int = 8

#: An empty pixel with at least this many of its 8 neighbours covered is a
#: crack and takes their average: a pixel beside a straight silhouette has
#: at most 3 covered neighbours (5 at a concave corner), a 1-2 px crack 6-8.
HOLE_FILL_NEIGHBOURS: int = 5

#: Points per culling chunk (consecutive in Morton order): ~180 chunks for the
#: paper's 720k points, so CPU frustum tests cost well under a millisecond.
POINT_CHUNK: int = 4096

#: Display values accumulate in 32-bit fixed point with this many steps per
#: unit (1 = white after exposure): 1/65536 is far below 1/255 (and below half
#: float precision), and 1024 points of value 64 fit in 2^32 before overflow.
POINT_ACCUM_SCALE: float = 65536.0
POINT_ACCUM_MAX: float = 64.0

#: Width (px) of the lat-long sky map sampled for pixels without points; the
#: CIE clear sky changes by < 4 % per 0.35-deg texel, so bilinear lookup stays
#: far under 1/255 of the direct evaluation.
SKY_MAP_WIDTH: int = 1024

#: Fidelity of an exported frame against a direct render (issue 6): mean
#: absolute 8-bit difference after the common tone map, and share of pixels
#: where the mesh is but no point was drawn.
EXPORT_MEAN_ABS_TOL_8BIT: float = 2.0
EXPORT_HOLE_FRACTION_TOL: float = 0.005
