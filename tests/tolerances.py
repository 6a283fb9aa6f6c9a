"""The tests' numeric bounds, each named once with where it comes from.

A name says what is compared; its comment says why the bound is what it is
(round-off of the arithmetic, a quadrature's accuracy, a storage format's step,
a published value's digits, sampling noise). Bounds the library itself owns
(the Radiance, element-integral and analytic-illuminance budgets) live in
skypoint.defaults and are imported from there.
"""
from __future__ import annotations

# --- float64 round-off -----------------------------------------------------------

#: One formula evaluated along two float64 paths (vectorised vs scalar, scaled
#: vs unscaled, a few hundred operations): ulp 2.2e-16, 1e-12 leaves ~1e4 ulps.
F64_REL = 1e-12
#: A float64 quantity of order 1 that is exactly 0 or 1 in real arithmetic
#: (unit-vector norms, dot products with a normal, exact camera positions).
F64_ABS = 1e-12
#: float64 sums over hundreds to thousands of sky elements in another order,
#: or of solid angles formed as differences of cosines (cancellation).
F64_SUM_REL = 1e-9
#: float64 through a 4x4 view-projection and a divide, or a walk of trig
#: steps, on values up to ~100 (pixels, metres): ~1e-14 relative, 1e-9 slack.
F64_TRANSFORM_ABS = 1e-9
#: The sky's own horizontal integral against scipy's nquad at epsrel 1e-10
#: per axis with breakpoints at the sun: both converged, 1e-8 between them.
SCIPY_QUADRATURE_REL = 1e-8
#: A Julian day near 2.4e6 in float64: ulp 4.7e-10 d; 1e-6 d is 0.09 s.
JULIAN_DAY_ABS = 1e-6
#: The corner view factor of a 1e7 x 1e7 rectangle 1 above against its
#: infinite limit 1/4: the arctan's tail is 1/x = 1e-7.
VIEW_FACTOR_LIMIT_ABS = 1e-6

# --- float32 and float16 storage -------------------------------------------------

#: float32 storage or GPU arithmetic of one value (ulp 2^-23 = 1.2e-7
#: relative, ~8 ulps): EXR channels, stored lux, parsed albedo, areas.
F32_REL = 1e-6
#: A float32 value below 8 (ulp <= 4.8e-7) where it is near 0 or stored
#: absolutely: albedo, heights of a few metres, colours near black.
F32_UNIT_ABS = 1e-6
#: Absolute floor, in lux, beside F32_REL for stored lux near zero (shadowed
#: points), where a relative bound means nothing.
F32_LUX_ABS = 1e-3
#: A float32 result of a chain of a few dozen operations (dot products,
#: sums over elements or pixels, a depth read back): ~100 ulps.
F32_CHAIN_REL = 1e-5
#: Heights found by float32 ray casts at coordinates of ~100 m (ulp 7.6e-6 m).
F32_RAYCAST_HEIGHT_ABS = 1e-5
#: Eye heights over a 1:20 float32 slope 270 m long, found by ray casts:
#: float32 at 270 m rounds at 3e-5 m; 1 mm is slack.
TERRAIN_HEIGHT_ABS = 1e-3
#: RGB9E5 keeps 9 significant bits of a pixel's largest channel: <= 2^-9.
RGB9E5_REL = 2.0**-9
#: float16 (10 stored mantissa bits): rounding 2^-11 = 4.9e-4 relative.
HALF_FLOAT_REL = 1e-3
#: A uniform sky through the renderer's f4 sky cube into the frame: float32
#: rounding only; 1e-3 is far under the 1/255 an 8-bit frame resolves.
SKY_CUBE_REL = 1e-3
#: The CPU renderer's own log2 against libm's: the polynomial's error, to a
#: couple of billionths over 2^-30 .. 2^30.
CPU_LOG2_ABS = 2e-9

# --- quadrature of the sky elements ----------------------------------------------

#: A vertical plane's unshadowed light from the elements against pi L / 2:
#: sin Z = sqrt(1 - mu^2) has a branch point at the zenith, so the cells
#: touching it converge slower (~1e-6).
ZENITH_BRANCH_QUADRATURE_REL = 1e-5
#: 300 elements' sum of L w cos Z against the sky's integral: the split's
#: quadrature error (under 0.1 %, tests/core/test_sky_elements.py).
ELEMENT_SUM_REL = 1e-3

# --- colour ----------------------------------------------------------------------

#: 8-bit sRGB 128/255 = 0.502 decodes to 0.2158, against 0.2140 for exact 0.5:
#: one 8-bit step of the file's colour.
SRGB_8BIT_ABS = 2e-3
#: CIE daylight locus at 6504 K against D65's xy as published (4 decimals).
DAYLIGHT_LOCUS_XY_ABS = 3e-4
#: Rec. 709 RGB of D65's xy, the xy given to 4 decimals: RGB within 5e-4 of 1.
XY_4_DECIMALS_RGB_ABS = 5e-4
#: Kim et al.'s cubic spline of the Planckian locus: a fit good to ~1e-3 in x, y.
PLANCKIAN_SPLINE_XY_ABS = 1e-3
#: 0.00249 (the CIE overcast sky's excess over 7/9 pi) quoted to three
#: figures: the last figure's rounding.
QUOTED_THREE_FIGURES_ABS = 5e-5
#: Sky pixels' mean of R, G, B against the sky's luminance L: a colour of
#: luminance 1 has an RGB mean of 1 only if grey (luma weights 0.21/0.72/0.07).
SKY_PIXEL_RGB_MEAN_REL = 0.2

# --- light: sampling and shading -------------------------------------------------

#: An open plane under the uniform sky in a still: the elements' sum is exact
#: to quadrature, so what remains is float32 accumulation and self-shadowing
#: (which must be none): 0.5 %.
OPEN_PLANE_STILL_REL = 5e-3
#: Direct sun on lit ground pixels of a still against DNI sin(alt): float32
#: normals, directions and surface points per pixel.
SUN_ON_LIT_GROUND_REL = 1e-3
#: CIE 171:2006's roof-opening cases: the issue's 2 %; the opening's edges cut
#: elements, sampling keeps the error near 0.5 %.
ROOF_OPENING_REL = 0.02
#: The committed canyon sample's floor centre against W / sqrt(W^2 + 4 H^2):
#: 16 jittered samples keep Monte-Carlo noise under 1 %; the rest is the 400 m
#: length (< 0.1 %) and the sensor's 1 cm height.
CANYON_SAMPLE_REL = 0.02
#: LOD's error on the two ray engines (packets vs buffer): the same rays, but
#: ties at the threshold may round either way; 2 % of the error itself.
RAY_ENGINE_LOD_ERROR_REL = 0.02
#: The townscape's total light (sum over 300 points) against Radiance: one
#: jittered ray per element, noise that averages out over the points.
TOWN_TOTAL_LIGHT_VS_RADIANCE_REL = 0.01
#: The street path's targets LOOK_AHEAD ahead along the smoothed route: the
#: chord is shorter at bends.
LOOK_AHEAD_CHORD_REL = 0.1
#: The ground TIN through the footprint bases: it is built on them, so only
#: the 1 cm merging of bases at one plan position (the lowest kept) and the
#: OBJ's 0.1 mm writing stand between them; "a few cm" of the brief.
TIN_BASE_ABS = 0.03
#: A street canyon: share of a city path's frames with walls within
#: street_canyon's reach both left and right (crossings and squares have none on one side).
STREET_CANYON_SHARE = 0.8
#: The view along the street: the heading is the route's chord over the next
#: LOOK_AHEAD / 2, so it leads the tangent at bends by at most half their turn.
STREET_VIEW_TANGENT_DEG = 40.0
#: No frame faces a wall nearer than this (m): the route keeps MIN_CLEARANCE
#: (3 m) from anything built and turns before it meets a wall.
STREET_FORWARD_MIN_M = 3.0
#: A --via route passes its waypoints within this (m): a waypoint on a cell
#: too narrow moves to the nearest walkable cell (a cell's diagonal plus the
#: clearance), the smoothing is pinned back onto it.
STREET_VIA_ABS = 4.0

# --- video -----------------------------------------------------------------------

#: An MP4's average frame rate: a rational of the container's time base.
VIDEO_RATE_REL = 1e-3


# Bounds moved from skypoint/defaults.py

#: Solar position against published reference values: NREL SPA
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

# --- the sun's place from a CRS --------------------------------------------------

#: A datum's latitude/longitude against WGS 84's (Amersfoort's ~100 m, ETRS89's < 1 m): 0.002 deg is ~200 m,
#: and a sun computed 200 m away moves by ~0.002 deg too.
DATUM_DEG = 2e-3
#: PROJ's meridian convergence against a 1e-5 deg (~1 m) forward-projected step due north: the step's own
#: curvature error is ~1e-7 deg and float64 on 1e6 m coordinates ~1e-9 m, so 1e-6 deg is slack.
FINITE_DIFFERENCE_DEG = 1e-6
#: PROJ's convergence against the closed-form series (transverse Mercator to third order in the
#: longitude difference; the spherical oblique stereographic for RD New): the neglected terms within ~3 deg
#: of the centre are < 1e-3 deg; 0.01 deg is the bound the issue asks (a sun 0.01 deg off moves no shadow).
CONVERGENCE_FORMULA_DEG = 1e-2

#: A city read from its source file (CityJSON, CityGML) against the OBJ conversion
#: beside it: area per class within 0.1 % (the two triangulations
#: differ only on the few bow-tie and sliver polygons the sidecars list), bounds
#: within 1 mm (the OBJ's coordinates are written to 1 mm).
CITY_AREA_REL_TOL: float = 1e-3
CITY_BOUNDS_TOL_M: float = 1e-3

# --- relighting from the stored sky basis ----------------------------------------

#: Relit against a direct colouring (no LOD, 471 elements x 8 jittered rays) of
#: the same sky, mean |dE| / mean E of the sky light: the relit light samples each
#: of 576 cells (1/576 of the hemisphere) with 3 jittered rays, so a point whose
#: horizon crosses k cells has a binomial error of ~sqrt(k) * E/576 * sqrt(2/9);
#: with k ~ 50 that is ~0.3 % per point, the reference's own rays add ~0.2 %,
#: and the issue's bound 1 % leaves 2x room over the two noises together.
RELIT_VS_DIRECT_MEAN_REL: float = 0.01
#: Its bias (mean dE / mean E): noise averages out over the points, what is left is
#: the cells straddling a point's plane (cos ~ 0 there, ~delta^2/4 ~ 0.1 % of E) and the
#: sun's cell (luminance varying within it against 3 rays): 0.5 %.
RELIT_BIAS_REL: float = 0.005
#: An unobstructed point relit against the sky's own horizontal (or plane)
#: integral: every cell fully visible, each integrated with 8 x 8 Gauss nodes,
#: summed in float32 over 144 table entries (~1e-6); 1e-4 is the quadrature near the sun.
RELIT_OPEN_REL: float = 1e-4
#: Mean sky view factor of points on a canyon floor, relit, against
#: W / sqrt(W^2 + 4 H^2): the 80 m canyon's ends (canyon_end_error) plus the mean
#: of binomial cell noise over 2000 points (~0.3 % / sqrt(2000)): 0.5 % on top of the ends.
RELIT_SVF_REL: float = 0.005
#: Points lit by the sun in a relit colouring and shadowed in a direct one (or the
#: other way): the same one ray per point from the same origin, so none; the
#: issue's bound 0.5 %.
SUN_LIT_DISAGREEMENT: float = 0.005
# --- sunlight hours --------------------------------------------------------------

#: Hours counted in 1-minute samples (the sun at each minute's middle) against a closed-form day length:
#: each of the two edges (sunrise, sunset) lands within half a sample, so one sample (1/60 h) bounds both;
#: the declination's drift over the day (~0.4 deg around an equinox, under 0.01 deg at a solstice) moves
#: sunrise and sunset by up to ~1 min more at 52 deg, hence two samples.
SUNHOURS_DAY_LENGTH_H = 2.0 / 60.0
#: A south-facing wall at 52 N on the March equinox against 12 h: the sun crosses the east-west line
#: 6 h either side of noon for a declination of 0, and the declination's ~0.4 deg drift over that day
#: moves each crossing by a few minutes (dt ~ d(decl) / (15 deg/h * cos(lat))): 5 min.
SUNHOURS_SOUTH_WALL_H = 5.0 / 60.0
#: The sampled count (grid rays, bisected) against one plain ray every minute: the issue's bound on the
#: median |difference|, in minutes. Bisection finds every edge its grid sees to one sample, so the median
#: point, whose edges the grid sees, differs by 0.
SUNHOURS_MEDIAN_VS_PLAIN_MIN = 1.0
#: Its mean |difference| (minutes): a shadow or a facing window shorter than the grid step is missed
#: whole (up to `coarse` minutes) on the few points that have one; docs/sunhours.md#accuracy measures
#: the mean on the townscape well under this.
SUNHOURS_MEAN_VS_PLAIN_MIN = 2.0
#: A shadow-study frame against `export` of the database relit (`skypoint relight`) with the same
#: instant's sky, same frame and exposure (8-bit levels): the same kernel, rays and renderer on the
#: same float32 colours, so only the stored column's round trip could differ; 2 levels is the issue's bound.
STUDY_VS_RELIT_EXPORT_MAX_8BIT = 2
#: Levels (8-bit) a pixel must brighten or darken by to count as a moved shadow edge between
#: 09:00 and 15:00: a sunlit wall against its shadow differs by the sun's share, tens of levels.
STUDY_SHADOW_LEVELS = 20
#: Share of the frame's pixels that must brighten AND (other pixels) darken by that much: walls that
#: face east lose the sun by 15:00 and walls that face west gain it; a global dimming does only one.
STUDY_SHADOW_SHARE = 0.005
# --- interreflection (skypoint/light/bounce.py) ----------------------------------

#: Mean over 200-300 points of a bounce against its analytic value: each
#: point's 256 stratified gather rays leave ~2-3 % noise, 1/sqrt(300) of it
#: on the mean, plus the faceted sphere (36 x 72 facets: ~0.3 % short of
#: the sphere's area) and the patches' 128-element sky (~1.4 % low).
BOUNCE_ENCLOSURE_MEAN_REL = 0.02
#: The endless ground's mean: the same sampling noise on the mean, the 2 km
#: ground's missing view near the horizon (1.5 m / 2 km) negligible.
BOUNCE_GROUND_MEAN_REL = 0.02
#: One point's indirect light from 256 stratified cosine-weighted rays: a
#: lit/unlit edge (the hole's rim, the horizon) crosses ~16 of the 16 x 16 strata.
BOUNCE_POINT_NOISE_REL = 0.15
#: Total light with one bounce against Radiance (rtrace -ad 2048, -aa 0) at
#: a few hundred points: the issue's bounds. Both sides sample hemispheres
#: (256 rays a gather here; Radiance's 2048 at the first bounce, fewer below),
#: so single points in deep shade, lit mostly by a few sunlit patches, carry
#: ~5-10 % noise; the median is held by the bulk.
BOUNCE_RADIANCE_MEDIAN_REL = 0.02
BOUNCE_RADIANCE_P95_REL = 0.10
# --- the shadow-map backend against Radiance (issue 25) -------------------------

#: Held-out random boxes: the issue's target (1 % median, 5 % p95 of |dE|/E)
#: plus Radiance's own noise at -ad 8192 (~0.2 % median / 0.7 % p95 against
#: the converged ray caster, a share of every point's difference).
GPU_VS_RADIANCE_MEDIAN = 0.01 + 0.002
GPU_VS_RADIANCE_P95 = 0.05 + 0.007
#: The sun's lit/shadow state against the exact sun ray: the issue's 0.5 % of
#: points (a point within a texel of a shadow edge may go either way).
GPU_SUN_DISAGREEMENT = 0.005
# --- streaming playback ----------------------------------------------------------

#: Streamed frames against the whole-database renderer's (the same chunks made the same way): each frame
#: draws the same points of the same pages in the same order, so they should be equal bit for bit; the
#: issue's bar, 99.9 % of the pixels, leaves room for an llvmpipe thread's rounding and nothing more.
STREAM_SAME_PIXELS: float = 0.999

#: play's relight provider against `skypoint relight` at the same instant:
#: the same kernel and the same sun rays, the provider's loop compiled
#: serial, the stage's parallel (fastmath may fuse the float32 sums apart).
PLAY_RELIGHT_RTOL = 1e-5
#: A relit colouring's indirect_lux against a direct colouring's with the
#: same bounces and sky: both take the same gather rays (the stored hits are
#: the rays the direct colouring casts, from the same receivers), so they
#: differ only in the patches' direct sky light: 128 elements of one ray
#: each there, the relight basis' cells (2^bits - 1 rays each) here, a few
#: per cent per patch, averaged over the tens of patches a receiver sees.
#: The mean |dE| over the mean E carries 1/sqrt(points) of that ...
RELIT_BOUNCE_MEAN_REL = 0.01
#: ... and single points (receivers seeing a few sunlit patches near a
#: shadow edge, whose sky light is one of few terms) the per-patch noise.
RELIT_BOUNCE_P95_REL = 0.08
