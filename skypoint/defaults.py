"""One home for tolerances and defaults (STYLE: trimesh keeps them in one
documented place). Each value says where it comes from; tests import them."""
from __future__ import annotations

#: Albedo of a triangle whose material gives none: a mid grey, close to the
#: 0.2-0.3 of weathered concrete and asphalt used in daylighting studies.
DEFAULT_ALBEDO: tuple[float, float, float] = (0.35, 0.35, 0.35)

#: The point renderer's methods (skypoint.render.points): auto, the choice
#: of play and export, picks cpu on software GL (llvmpipe, where the compiled
#: loops beat the compute shader on the same cores) and compute on a GPU.
POINT_METHODS: tuple[str, ...] = ("auto", "compute", "cpu", "points")

#: Triangles with area below this (m^2) are degenerate and dropped on load:
#: 1e-10 m^2 is far under the 1 mm vertex grid of the city models (1e-6 m^2).
DEGENERATE_AREA_M2: float = 1e-10

#: Vertices this far from the origin (m) are warned of on load: float32, the
#: GL passes' and the database's positions, steps 1/128 m there (7.8 mm,
#: a tenth of a pixel at 20 m at the paper's 512 px over 60 degrees) and
#: twice that at each doubling; 3 cm at projected coordinates of 4e5 m.
#: The bundled cities are moved near the origin for this.
FAR_FROM_ORIGIN_M: float = 65536.0

#: Number of sky elements the paper used in its experiments (section 5).
PAPER_ELEMENTS: int = 471

#: Resolution and frame count of the paper's animation experiment.
PAPER_RESOLUTION: tuple[int, int] = (512, 512)
PAPER_FRAMES: int = 30

#: Luminous efficacy Radiance uses to read radiance as luminance (lm/W).
RADIANCE_EFFICACY: float = 179.0

#: Solid angle of the sun's disk (sr): radius 0.2666 deg (mean), pi*r^2.
SUN_SOLID_ANGLE_SR: float = 6.8e-5

# --- sky (issue 3) -----------------------------------------------------------

#: Gauss-Legendre nodes per axis inside each sky cell (in cos Z and azimuth).
#: The CIE luminance is smooth inside a cell except at the sun's cusp; 6x6 nodes
#: integrate a cell of the 471-element split to ~1e-7 relative (tests check 1e-3).
SKY_CELL_GAUSS_NODES: int = 6

#: Gauss-Legendre nodes per axis for the whole-hemisphere sky integral (four
#: blocks meeting at the sun, so the circumsolar cusp sits on block corners).
SKY_HEMISPHERE_GAUSS_NODES: int = 96

#: Most elements an epsilon may ask for: 200k directional lights is far past
#: any shadow-map budget; a smaller epsilon is almost surely a typo.
MAX_SKY_ELEMENTS: int = 200_000

#: Delta T = TT - UT (s) when a sky file gives none: IERS value for 2024-2026
#: is 69.1-69.3 s; 1 s of error moves the sun by 0.004 deg.
DEFAULT_DELTA_T_S: float = 69.2

#: Standard atmosphere for solar refraction when the sky file gives none (SPA).
DEFAULT_PRESSURE_MBAR: float = 1013.25
DEFAULT_TEMPERATURE_C: float = 12.0

#: Solar position accuracy required by issue 3 against published reference
#: values (NREL SPA claims +-0.0003 deg; NOAA's spreadsheet ~0.0167 deg).
SOLAR_POSITION_TOL_DEG: float = 0.02

#: Sum of L*cos(Z)*dw over ~471 elements vs a fine quadrature (issue 3).
SKY_ELEMENT_INTEGRAL_REL_TOL: float = 1e-3

#: Radiance rtrace vs skypoint, unobstructed horizontal point. Sky: -ad 8192
#: stratified hemisphere samples; plain Monte Carlo would have ~1/sqrt(8192)
#: = 1.1 % noise, stratification lowers it, the clear sky's circumsolar peak
#: raises it, so 2 %. Sun: one deterministic source ray, only the disk's
#: solid-angle and cosine rounding remain, so 1 %.
RADIANCE_SKY_REL_TOL: float = 0.02
RADIANCE_SUN_REL_TOL: float = 0.01

#: Default chromaticity (correlated colour temperature, K, CIE daylight locus)
#: of the sky by CIE type group: overcast skies are near D65, clear blue skies
#: 10 000-25 000 K (Henderson, "Daylight and its spectrum"); uniform is neutral.
SKY_CCT_OVERCAST_K: float = 7000.0
SKY_CCT_INTERMEDIATE_K: float = 9000.0
SKY_CCT_CLEAR_K: float = 12000.0
SKY_CCT_UNIFORM_K: float = 6504.0

#: Direct sunlight CCT (K, Planckian locus) at the horizon and high in the sky,
#: and the altitude scale (deg) of the change: ~2000 K at sunrise rising to
#: ~5800 K above ~40 deg, the shape of measured beam CCTs.
SUN_CCT_HORIZON_K: float = 2000.0
SUN_CCT_HIGH_K: float = 5800.0
SUN_CCT_ALTITUDE_SCALE_DEG: float = 12.0

# --- point renderer (issue 6) ------------------------------------------------

#: Points whose view depth is within this fraction of a pixel's nearest depth
#: are averaged into it (Schuetz et al. 2021 use ~1 %): it blends the points of
#: one surface (anti-aliasing) but not a wall and what lies 1 % behind it.
POINT_DEPTH_TOLERANCE: float = 0.01

#: Points without normals are squares of side round(SPLAT_SCALE * sqrt(footprint)
#: * focal_px / depth): a point acquired at pixel spacing has
#: sqrt(footprint)*focal/depth >= 1 on its own frame, so 1.0 gives 1-px splats
#: there and grows them as the viewer approaches (points with normals are
#: surfels, see shaders/points_splat.glsl).
SPLAT_SCALE: float = 1.0

#: Largest reach (px) of a splat from its centre (the rasteriser's cost grows
#: with its square); the database's coverage test uses the same 8
#: (COVER_MAX_SPLAT_PX); off the path, nearer surfels are cut and may leave holes.
MAX_SPLAT_PX: int = 8

#: An empty pixel with at least this many of its 8 neighbours covered is a
#: crack and takes their average: a pixel beside a straight silhouette has
#: at most 3 covered neighbours (5 at a concave corner), a 1-2 px crack 6-8.
HOLE_FILL_NEIGHBOURS: int = 5

#: Points per culling chunk of the point renderer (consecutive in Morton
#: order): on the boxes path a quarter of the points in 4096-point chunks that
#: pass the frustum test lie outside it (60 % on the last frames), and a
#: smaller chunk's LOD follows its distance more closely; ~700 chunks for 720k
#: points keep the CPU's per-frame culling under a millisecond.
POINT_CHUNK: int = 1024

#: A pixel shows the nearest depth bucket's point centred nearest the pixel
#: centre; buckets keep this many float mantissa bits of the view depth, so
#: they are 2^-7 = 0.4-0.8 % of the depth wide (Schuetz et al. 2021 average
#: within ~1 %): points of one surface, hit by a pixel ray 1/2 px off at up
#: to 75 degrees incidence (depth change < 0.5 % at 512 px, 60 deg fov),
#: mostly share a bucket (across a bucket edge the nearer point wins), a
#: wall 1 % in front of another does not.
POINT_DEPTH_KEY_MANTISSA_BITS: int = 7

#: A surfel whose bounding sphere projects under this radius (px) covers at
#: most the pixel its centre is in, and is drawn as that one pixel without
#: the ellipse test (the fast path). On the boxes database's path that is
#: 9 % of the points drawn: 71 % are medium splats (a box of <= 4x4 px),
#: 4 % large and 16 % skipped (off screen or facing away).
POINT_FAST_SPLAT_PX: float = 0.5

#: The single-pass key (shaders/points_key.glsl) lengthens a point's depth by
#: up to this fraction with its distance from the pixel centre, so on one
#: surface the point centred nearest the pixel wins and a surface more than
#: this much nearer always does: the width of the two-pass key's depth
#: buckets (0.4-0.8 %); 0.3 px off costs 0.3 %, above the ~0.17 % depth step.
POINT_KEY_DIST_BIAS: float = 0.008

#: Width (px) of the lat-long sky map sampled for pixels without points; the
#: CIE clear sky changes by < 4 % per 0.35-deg texel, so bilinear lookup stays
#: far under 1/255 of the direct evaluation.
SKY_MAP_WIDTH: int = 1024

#: Fidelity of an exported frame against a direct render (issue 6): mean
#: absolute 8-bit difference after the common tone map, and share of pixels
#: where the mesh is but no point was drawn.
EXPORT_MEAN_ABS_TOL_8BIT: float = 2.0
EXPORT_HOLE_FRACTION_TOL: float = 0.005

#: What the point renderer reaches today against the ID-buffer reference on the
#: townscape's acquisition frames (measured 2.65 at 200x120; 2.1 on a real
#: 400x240 database): above EXPORT_MEAN_ABS_TOL_8BIT because surfels of near
#: objects overhang their silhouettes. A regression bound, not the target.
POINT_FRAME_MEAN_ABS_REGRESSION_8BIT: float = 3.0
#: The same for frames drawing points acquired far back along the path at a
#: low resolution (tests/test_export.py: the townscape's first 24 frames,
#: every 4th, at 160x96; frames 3 and 5): 6.1 and 4.5. The street's points,
#: acquired at grazing angles 100 m back, smeared the shadow edges across it
#: while their surfels were many pixels long along the street (7.9-9.1 then);
#: SURFEL_MAX_ELONGATION keeps them within 2:1. A regression bound, not the
#: target.
EXPORT_LATER_FRAME_REGRESSION_8BIT: float = 7.5

# --- point database (issue 5) ----------------------------------------------

#: zlib level for point columns: level 1 is ~3x faster than 6 and within ~10 %
#: of its size on shuffled float columns (measured on the boxes sample).
DB_COMPRESS_LEVEL: int = 1

#: A column is stored compressed only if that saves at least this fraction:
#: below it, decompression time buys too little disk.
DB_COMPRESS_MIN_SAVING: float = 0.05

#: Coverage rule (paper §4.1, "already in the database"): a stored point is a
#: surfel (the ellipse through its acquisition pixel's corners, coverage.py)
#: and covers a pixel whose ray meets it within z * COVER_DEPTH_REL of the
#: mesh eye depth z there. 0.5 % is ~4x the 24-bit depth buffer's error at
#: 5 km with a 0.5 m near plane (z/near * 2^-24 = 6e-4).
COVER_DEPTH_REL: float = 0.005

#: A stored point also covers only if it faces the camera: cos(normal, to-eye)
#: >= this. Slightly negative so octahedral rounding (~1e-4) of a grazing
#: normal does not uncover it; a point on the far side of a wall has ~ -cos.
COVER_MIN_FACING_COS: float = -0.02

#: Pixels whose view ray meets its triangle at |cos| below this are grazing:
#: their footprint d^2 * omega / |cos| is clamped here (1/0.01 = 100 pixels
#: stretched along the surface is already far past any splat size).
FOOTPRINT_MIN_COS: float = 0.01

#: A point's surfel is the ellipse through its acquisition pixel's corners,
#: 1/cos longer along the acquisition ray's trace on the surface; its long
#: semi-axis is kept within this many times its short one. A grazing street's
#: point would otherwise stretch over many pixels of the view that comes
#: nearer and smear its one colour (a shadow's edge) along the street; capped,
#: the acquisition (the same rule: shaders/coverage.glsl, db/coverage.py)
#: leaves the rest of that strip uncovered and takes new points there where
#: a later frame sees it larger. `python bench/fidelity.py --max-splat-px 8`
#: (townscape, 72 frames at 400x240; mean 8-bit difference from direct
#: renders over frames 0-70): uncapped (100 = 1 / FOOTPRINT_MIN_COS) 683k
#: points, 2.67/255; 4: 563k, 1.98; 2: 606k, 1.75; 1.5: 702k, 1.85; 1 (discs):
#: 942k, 1.82. With --max-splat-px 2: uncapped 1.02M, 1.87; 2: 1.07M, 1.53.
#: (Measured before point LOD counted a point's area as its surfel's; after
#: it, 2 gives 1.77 and, with --max-splat-px 2, 1.55.)
#: Recorded in the database (meta surfel_max_elongation); one made before
#: it was: SURFEL_LEGACY_ELONGATION.
SURFEL_MAX_ELONGATION: float = 2.0
SURFEL_LEGACY_ELONGATION: float = 1.0 / FOOTPRINT_MIN_COS

#: Points coloured per call of the illuminance engine (the issue's 256k): keeps
#: memory bounded (~0.5 KB per point with 471 elements of LOD scratch) and lets
#: one shadow-map set serve many small per-frame chunks.
COLOUR_BATCH_POINTS: int = 262_144

#: Nearest-distance search (nearest.py): consecutive path segments per
#: bounding-sphere group (32 segments of a 300-frame street path are ~60 m;
#: measured with the numpy search it replaced, on a 600 m path with points up
#: to ~150 m off it: 8 -> 250 ms, 16 -> 165, 32 -> 135 per 100k points, all
#: segments 270).
NEAREST_GROUP_SEGMENTS: int = 32

# --- illuminance at points (issue 4) ----------------------------------------

#: Ray origins move this far (m) along the normal before a visibility ray is
#: cast: ~8 float32 ulps at 2 km from the origin (ulp 1.2e-4 m), so Embree
#: never re-hits the point's own surface, yet far under any wall thickness
#: or gap in the city models (vertices on a 1 mm grid, walls >= 0.1 m apart).
RAY_ORIGIN_OFFSET_M: float = 1e-3

#: Jittered directions tabulated per sky element (a 4 x 4 stratified grid in
#: cos Z and azimuth); each (point, element) pair takes one by a per-point
#: hash, so visibility is sampled over the element's area, not only its
#: centre (one direction gives +-20 % in narrow openings at ~500 elements).
ELEMENT_STRATA: int = 16

#: Points per internal chunk of the engine: 32768 points x 471 elements of
#: float32 scratch is ~62 MB per array (<= 15M rays a chunk). Larger chunks
#: mean fewer compiled-loop launches and numpy passes per point: the boxes
#: colouring of `python bench/preprocess.py` took 13.9 s with 8192 and 9.9 s
#: with 32768. Larger still would double the scratch (and the open3d
#: fallback's ray buffer, 24 B a ray) for little more.
ENGINE_CHUNK_POINTS: int = 32768

#: Default pixel solid angle (sr) behind alpha = 1/Omega_pixel of the LOD rule:
#: the paper's 512 px high view at a 60 deg vertical field of view,
#: (2 tan(30 deg) / 512)^2.
LOD_PIXEL_SOLID_ANGLE_SR: float = (2.0 * 0.5773502691896258 / 512.0) ** 2

#: Default mu as a fraction of the exposure white (the lux of an unshadowed
#: white horizontal surface, sky + sun, which tonemap maps to 0.8): a
#: residual of white/204 lux over one pixel is one 8-bit step of linear
#: display value (0.8 / 204 = 1/255). Measured on the boxes sample (street
#: points, 1-pixel footprints): white/204 gives 1.5 % mean sky error (the
#: dropped near-horizon elements are mostly hidden in streets, which the
#: scaled ambient only partly captures), white/408 0.9 %, white/816 0.6 %;
#: so a quarter of an 8-bit step, well under 1/255 in the image.
LOD_MU_WHITE_FRACTION: float = 1.0 / 816.0

#: Shadow-map tile size (texels) per sky element and per region, and for the
#: sun (sharper: the sun's shadow edge is the one a viewer sees).
SHADOW_TILE_TEXELS: int = 256
SUN_TILE_TEXELS: int = 2048

#: Depth atlas side (texels): 16 x 16 tiles of 256^2 per pass (4096^2 float
#: depth is 64 MB, within any GL 4.3 driver's texture limit of >= 16384).
SHADOW_ATLAS_TEXELS: int = 4096

#: Spatial grid regions (paper §3.2) split until a region holds at most this
#: many points or is this small (m): with 256 texels a 24 m region gives
#: ~10 cm texels on the ground for high elements (more for grazing light).
REGION_MAX_POINTS: int = 65_536
REGION_MIN_SIZE_M: float = 24.0

#: Shadow-map bias in texels: the receiver moves NORMAL_OFFSET * sin(incidence)
#: texels along its normal and the depth test allows SLOPE texels *
#: tan(incidence) more. Measured on a 10 m canyon with 0.3 m texels: offset 0
#: leaves 0.1 % acne on flat ground, 0.25 none, and each further 0.25 texel
#: lifts floor points into ~0.7 % more sky; so 0.25. A receiver more than ~2
#: texels behind a thin wall stays shadowed.
SHADOW_NORMAL_OFFSET_TEXELS: float = 0.25
SHADOW_SLOPE_BIAS_TEXELS: float = 1.0
SHADOW_CONSTANT_BIAS_M: float = 2e-3

#: Triangle buckets for per-map culling: the scene's triangles sorted into a
#: grid of about this many cells in plan, each cell one contiguous index range.
SHADOW_BUCKETS: int = 1024

#: Tolerances of the illuminance tests, from physics: the analytic canyon
#: view factor is exact for an infinite canyon, the finite one is made long
#: enough that its own error is < 0.1 %, so 1 % is the sampling budget.
ILLUMINANCE_ANALYTIC_REL_TOL: float = 0.01

#: The aureole round the sun where the adaptive sky split uses a threshold
#: SKY_CIRCUMSOLAR_TIGHTENING times smaller than epsilon. The CIE indicatrix
#: exp(d*chi), d = -3, drops by half every 13 deg and has a cusp at the sun: the
#: paper (§3.1) samples finely there "because the luminance changes rapidly",
#: which an energy threshold alone does not do when the horizon is as bright.
SKY_CIRCUMSOLAR_DEG: float = 10.0
SKY_CIRCUMSOLAR_TIGHTENING: float = 4.0

#: Largest splat half-size (pixels) the coverage test draws for one stored
#: point; a surfel projecting larger (the camera came within a few pixel
#: footprints of it) covers only this much and new points fill the rest.
COVER_MAX_SPLAT_PX: int = 8

#: Fewest elements LOD keeps at a point (the brightest): the ambient residual
#: is scaled by the visible fraction of the kept elements, which needs some;
#: with none kept a far point in a shaded street got its whole unshadowed sky
#: (2 % mean error on the boxes sample), with 16 the error is under 1 %.
LOD_MIN_ELEMENTS: int = 16

#: Grid regions are also split while wider than REGION_MAX_SIZE_M unless they
#: hold fewer than REGION_MIN_POINTS: 64 m over 256 texels is 25 cm texels
#: for high elements, while sparse far points share one coarse map.
REGION_MAX_SIZE_M: float = 64.0
REGION_MIN_POINTS: int = 2048

#: Default mu with the sampled residual (the raycast default), as a fraction
#: of the exposure white (see LOD_MU_WHITE_FRACTION). The sampled residual is
#: unbiased, so mu bounds the light that is sampled rather than the error.
#: Measured, LOD on vs off, mean |dE|/E of sky lux: the sparse 1700-point
#: boxes test set 0.26 % at white/16, 0.40 % at white/4, 0.57 % at white/2,
#: 0.89 % at white; dense bench points (boxes, 300k triangles, 40k points)
#: 0.38 % at white/8 (1.23x fewer rays), 0.79 % at white/2 (1.53x). For scale:
#: LOD off itself, one jittered ray per element, is 1.6 % from a converged
#: 16-ray reference. white/4 keeps the test set at 0.4 %.
LOD_MU_SAMPLED_WHITE_FRACTION: float = 1.0 / 4.0


#: The pooled LOD residual (skypoint/light/pooled.py): the dropped elements are
#: sampled LOD_POOL_SPARSITY times more sparsely than the sampled residual's
#: (each sampled ray carrying that many times the threshold), and a point's
#: residual visible fraction is pooled over LOD_POOL_WINDOW points of its
#: plane orientation, in Morton order, within LOD_POOL_REACH_M.
#: `python bench/illuminance.py` (boxes, 619k points, every point keeping its
#: 16 brightest elements), mean |dE|/E of sky lux from a converged 16-ray
#: reference, where LOD off is 1.57 %: a 129-point window within 0.5 m gave
#: 0.97 / 1.14 / 1.29 % at sparsity 1 / 2 / 3 (2.3x / 3.3x / 3.8x faster than
#: LOD off); 257 points within 1 m, 1.05 % at sparsity 2 in the same time;
#: 513 points, 1.01 % but 10 % slower; reach 2 m, 1.22 % (the shadows change).
#: With the starts spread along the window (pooled.window_starts) and the
#: biweight (mean |dE|/E from a 16-ray reference; boxes: bench/illuminance.py's
#: 619k points, 40k scored; townscape: its 683k database points, 100k
#: scored; LOD off 1.57 / 3.61 %;
#: the boxes times of one scratch run, LOD off ~13 s there): sparsity 2,
#: 257 points within 1 m 0.80 / 2.92 % (hash starts 0.91 / 3.08 %);
#: 2, 513 within 1.5 m 0.75 / 2.86 %; 3, 513 within 1.5 m 0.83 / 3.01 % in
#: ~15 % less time; 4, 513 within 1.5 m 0.90 / 3.09 %; 3, 385 within
#: 1.25 m 0.85 / 3.07 %. Sparsity 3 with 513 points within 1.5 m: both more
#: accurate and faster than the hash starts at 2.
LOD_POOL_SPARSITY: float = 3.0
LOD_POOL_WINDOW: int = 513
LOD_POOL_REACH_M: float = 1.5
#: Default mu of the pooled residual, a fraction of the exposure white so
#: large that every point keeps only its LOD_POOL_MIN_ELEMENTS brightest
#: elements (with more kept, bench/lod_estimators.py found the pooled estimate
#: no better).
LOD_MU_POOLED_WHITE_FRACTION: float = 1e6
#: The pooled residual's LOD_MIN_ELEMENTS: a kept element's one jittered ray
#: is noisier than the pooled estimate, so keeping fewer is both faster and
#: nearer the reference (boxes, sparsity 2, 257 points within 1 m: 16 kept,
#: 1.05 % from the converged reference; 8, 0.97 %; 4, 0.89 % and ~25 %
#: faster; farther from LOD off, 1.49 -> 1.70 %, whose noise it no longer
#: shares for the kept ones). With the biweight window and the dark points
#: sampled at the point (all database points, 16-ray reference on every
#: point, scratch runs): 4 kept, boxes 0.72 % in 3.64 s, townscape 3.31 % in
#: 3.21 s; 2 kept, 0.71 % in 3.25 s and 3.19 % in 3.06 s; 1 kept, 0.75 % in
#: 3.09 s and 3.23 % in 2.96 s (LOD off 11.5 s and 9.4 s there). The
#: threshold is the last kept element's E_i, so fewer kept also samples the
#: rest more sparsely. At least 1: the threshold sets the sampling rate.
LOD_POOL_MIN_ELEMENTS: int = 2
#: A point whose window's weight (the biweight, pooled.window_sums) is under this many
#: points at its own position (itself included) is cast again with the
#: sampled residual (LOD_MIN_ELEMENTS kept, at its default mu): pooling a
#: handful of points is noisier than sampling at the point (a sparse
#: database, a lone sensor, a point in a shade its neighbours are not in;
#: `python bench/lod_pooled.py` scores it).
LOD_POOL_MIN_NEIGHBOURS: float = 4.0
#: With LOD_POOL_KERNEL the pooled residual weighs a neighbour r m away by (1 - r^2 / R^2)^2,
#: R = LOD_POOL_REACH_M (the biweight, half at 0.54 R): the dimmer sky's
#: visibility changes over the distance to the occluders, and near a wall
#: base or in a gap that is well under a metre. Chosen from scratch runs,
#: with a Gaussian exp(-r^2 / (2 s^2)) cut at R, on the database points of both samples
#: (20k-point 16-ray reference, mean |dE|/E; unweighted with 8 neighbours:
#: boxes 0.77 %, townscape 4.90 %, 1.8 / 2.2 % of points cast again):
#: s = 0.5 m 0.72 / 4.55 %, 0.35 m 0.73 / 4.21 % (2.9 / 3.2 % cast again),
#: 0.25 m 0.77 / 3.97 % (4.8 / 5.8 %); LOD off there 1.41 / 3.58 %.
#: On all points of each (a 16-ray reference for every point; the 20k
#: subsets' means spread 4.1-6.9 % on the townscape, whose mean the
#: 0.2 % of points with under 1 % of their open sky dominate), with the
#: points whose own residual rays all missed the sky cast again (0.4 % of
#: the townscape's): unweighted 0.76 / 3.30 %, s = 0.5 m 0.72 / 3.27 %
#: (1.6 / 1.9 % cast again), s = 0.35 m 0.73 / 3.30 % (2.9 / 3.2 %); the
#: biweight over R = 1 m (as s = 0.5 m, without the exp that had doubled
#: the pooling's time) 0.72 / 3.31 % (2.1 / 2.3 % cast again).
LOD_POOL_KERNEL: bool = True
#: The pooled residual pools a point only with neighbours whose kept
#: elements' visible fraction is within this of its own: a point under an
#: overhang or in a gap, beside open ground of the same orientation, would
#: otherwise take the open ground's sky.
LOD_POOL_GUIDE_TOLERANCE: float = 0.25
