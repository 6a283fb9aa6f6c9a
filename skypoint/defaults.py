"""The tunable defaults, one frozen dataclass per stage and one instance of
each (``defaults.LOD.pool_window``). Every field gives its unit and where the
value comes from; the measurements behind a choice are in bench/results/.
Physical and standard constants are in skypoint.constants, test bounds in
tests/tolerances.py. Compiled code that needs a value at compile time binds it
to a module global (``BLOCK = defaults.RAYCAST.stratum_block_points``)."""
from __future__ import annotations

from dataclasses import dataclass

from skypoint.constants import D65_CCT_K, PAPER_ELEMENTS


@dataclass(frozen=True)
class SceneDefaults:
    """Loading a scene (skypoint.scene)."""

    #: Albedo of a triangle whose material gives none: a mid grey, near the
    #: 0.2-0.3 of weathered concrete and asphalt in daylighting studies.
    albedo: tuple[float, float, float] = (0.35, 0.35, 0.35)
    #: Triangles smaller than this (m^2) are dropped on load: far under the 1 mm
    #: vertex grid of the city models (1e-6 m^2).
    degenerate_area_m2: float = 1e-10
    #: A model reaching this far from (0, 0, 0) (m) gets a non-zero origin on
    #: loading (skypoint.scene.core.pick_origin): float32 steps 1/128 m there.
    far_from_origin_m: float = 65536.0


@dataclass(frozen=True)
class SkyDefaults:
    """Splitting the sky into elements and its colour (skypoint.sky; docs/sky.md)."""

    #: Sky elements when neither the sky file nor the caller says: the paper's.
    elements: int = PAPER_ELEMENTS
    #: Gauss-Legendre nodes per axis (cos Z, azimuth) inside one sky cell: the
    #: CIE luminance is smooth there but at the sun's cusp.
    cell_gauss_nodes: int = 6
    #: Gauss-Legendre nodes per axis of the whole-hemisphere integral (four
    #: blocks meeting at the sun, so its cusp sits on block corners).
    hemisphere_gauss_nodes: int = 96
    #: Most elements an epsilon may ask for: far past any shadow-map budget, so
    #: a smaller epsilon is almost surely a typo.
    max_elements: int = 200_000
    #: Radius (deg) of the aureole where the split's threshold is
    #: circumsolar_tightening times smaller: the paper's §3.1 fine sampling
    #: round the sun, where the CIE indicatrix halves every 13 deg.
    circumsolar_deg: float = 10.0
    circumsolar_tightening: float = 4.0
    #: Sky CCT (K, CIE daylight locus) by CIE type group: overcast near D65,
    #: clear blue skies 10 000-25 000 K (Henderson, "Daylight and its spectrum").
    cct_overcast_k: float = 7000.0
    cct_intermediate_k: float = 9000.0
    cct_clear_k: float = 12000.0
    #: The uniform sky is neutral: D65.
    cct_uniform_k: float = D65_CCT_K


@dataclass(frozen=True)
class SunDefaults:
    """The sun's colour (skypoint.sky.colour; docs/sky.md)."""

    #: Direct-beam CCT (K, Planckian locus) at the horizon and high in the sky,
    #: and the altitude scale (deg) between them: the shape of measured beam CCTs.
    cct_horizon_k: float = 2000.0
    cct_high_k: float = 5800.0
    cct_altitude_scale_deg: float = 12.0


@dataclass(frozen=True)
class PointRendererDefaults:
    """Drawing a point database (skypoint.gl.point_renderers; docs/playback.md)."""

    #: The renderer's methods; auto picks cpu on software GL and compute on a GPU.
    methods: tuple[str, ...] = ("auto", "compute", "cpu", "points")
    #: Points within this fraction of a pixel's nearest depth are averaged into
    #: it (Schuetz et al. 2021 use ~1 %): one surface blends, a wall 1 % behind does not.
    depth_tolerance: float = 0.01
    #: Splat side of a point without normals: round(splat_scale * sqrt(footprint)
    #: * focal_px / depth), so 1 px on the frame that acquired it.
    splat_scale: float = 1.0
    #: Largest reach (px) of a splat from its centre: the raster loops grow with
    #: its square and are built and tested up to it; nearer surfels are cut.
    max_splat_px: int = 8
    #: An empty pixel with at least this many of its 8 neighbours covered is a
    #: crack: a straight silhouette gives at most 3 (5 at a concave corner).
    hole_fill_neighbours: int = 5
    #: Points per culling chunk (consecutive in Morton order; docs/playback.md#culling).
    chunk_points: int = 1024
    #: Float mantissa bits of the view depth kept in the two-pass key: buckets
    #: 2^-7 = 0.4-0.8 % of the depth wide, one surface per bucket.
    depth_key_mantissa_bits: int = 7
    #: A surfel whose bounding sphere projects under this radius (px) is drawn
    #: as the one pixel its centre is in (the fast path).
    fast_splat_px: float = 0.5
    #: Splats reaching at most this far (px) take the hot pass over a box of at
    #: most 4x4 pixels (shaders/points_fast.glsl): the most a 4-pixel row holds.
    medium_splat_px: float = 1.5
    #: The single-pass key (shaders/points_key.glsl) lengthens a depth by up to
    #: this fraction with the distance from the pixel centre: the buckets' width.
    key_dist_bias: float = 0.008
    #: Width (px) of the lat-long sky map behind the points: 0.35 deg texels, over
    #: which the CIE clear sky changes < 4 %.
    sky_map_width_px: int = 1024
    #: Point LOD: a far chunk draws this many points per pixel its surface can
    #: cover, enough for the crack fill to close the gaps (docs/playback.md#lod).
    lod_points_per_pixel: float = 2.5
    #: Workgroup size and points per thread of the compute passes.
    workgroup_size: int = 128
    points_per_thread: int = 8
    #: Points per block of make_cloud's and pack_points' float64 work, which
    #: bounds their temporaries to a few tens of MB.
    build_block_points: int = 1 << 18


@dataclass(frozen=True)
class AcquireDefaults:
    """Acquiring points along the path (skypoint.preprocess.acquire; docs/database.md#coverage)."""

    #: A stored point covers a pixel whose ray meets its surfel within
    #: z * cover_depth_rel of the mesh depth z (paper §4.1): ~4x a 24-bit depth
    #: buffer's error at 5 km with a 0.5 m near plane.
    cover_depth_rel: float = 0.005
    #: ... and only if cos(normal, to-eye) >= this: slightly negative so the
    #: octahedral normal's rounding (~1e-4) does not uncover a grazing point.
    cover_min_facing_cos: float = -0.02
    #: Below this |cos| a view ray is grazing and its footprint d^2 omega / |cos|
    #: is clamped (100 pixels along the surface).
    footprint_min_cos: float = 0.01
    #: Cap on a surfel's long semi-axis over its short one, so a grazing street
    #: point does not smear one colour along the street (docs/database.md#surfels).
    surfel_max_elongation: float = 2.0
    #: The largest reach (px) a new database's surfels cover with: what the
    #: point renderer can draw, POINTS.max_splat_px.
    cover_max_splat_px: int = PointRendererDefaults.max_splat_px


@dataclass(frozen=True)
class DatabaseDefaults:
    """The point store (skypoint.db; docs/database.md)."""

    #: zlib level of the point columns: level 1 is near level 6's size on
    #: shuffled float columns, for much less time.
    compress_level: int = 1
    #: A column is stored compressed only if that saves at least this fraction.
    compress_min_saving: float = 0.05
    #: The surfel cap of a database made before meta max_splat_px was recorded:
    #: acquisition covered with 8 px then.
    legacy_max_splat_px: int = 8
    #: The elongation of a database made before meta surfel_max_elongation was
    #: recorded: uncapped, 1 / AcquireDefaults.footprint_min_cos.
    legacy_elongation: float = 1.0 / AcquireDefaults.footprint_min_cos


@dataclass(frozen=True)
class PreprocessDefaults:
    """The preprocess stages (skypoint.preprocess.pipeline, nearest, colour)."""

    #: Points coloured per call of the illuminance engine: bounds memory (~0.5 KB
    #: a point of LOD scratch at 471 elements); one shadow-map set serves many.
    colour_batch_points: int = 262_144
    #: Consecutive path segments per bounding-sphere group of the
    #: nearest-distance search (32 segments of a street path are ~60 m).
    nearest_group_segments: int = 32


@dataclass(frozen=True)
class RaycastDefaults:
    """CPU visibility rays (skypoint.light.raycast, embree, pooled; docs/visibility.md)."""

    #: Ray origins move this far (m) along the normal: ~8 float32 ulps at 2 km
    #: from the origin, far under any wall thickness (>= 0.1 m) of the models.
    ray_origin_offset_m: float = 1e-3
    #: Jittered directions per sky element (a 4 x 4 stratified grid in cos Z and
    #: azimuth), so visibility is sampled over the element, not at its centre.
    element_strata: int = 16
    #: Points per internal chunk of the engine: 32768 x 471 float32 scratch is
    #: ~62 MB an array (docs/visibility.md#chunks).
    engine_chunk_points: int = 32768
    #: Points per spatial block inside which rays are grouped by stratum class:
    #: consecutive rays start close together, so Embree's packets stay coherent.
    stratum_block_points: int = 256
    #: Points per task of the fused element loop (embree.py): (element, block)
    #: tasks in a scrambled order, so every thread gets cheap and long elements.
    element_task_points: int = 1024
    #: Points per task of pooled_cast: a task loops over every element for its
    #: points, so their sums stay private to it and in one order.
    pooled_task_points: int = 4096
    #: Pixels per task of the still LOD light's compiled loop, and per chunk
    #: (each chunk has its own group tables: G x elements x 16 bytes).
    still_task_pixels: int = 256
    still_chunk_pixels: int = 16384


@dataclass(frozen=True)
class LodDefaults:
    """Level of detail over sky elements (skypoint.light.lod, pooled; docs/lod.md)."""

    #: Pixel solid angle (sr) behind alpha = 1 / Omega_pixel of the LOD rule:
    #: the paper's 512 px high view over 60 deg, (2 tan(30 deg) / 512)^2.
    pixel_solid_angle_sr: float = (2.0 * 0.5773502691896258 / 512.0) ** 2
    #: Default mu of the scaled residual, a fraction of the exposure white:
    #: a quarter of one 8-bit display step over one pixel (docs/lod.md#mu).
    mu_white_fraction: float = 1.0 / 816.0
    #: Default mu of the sampled residual (the raycast default): it is
    #: unbiased, so mu bounds the light sampled rather than the error.
    mu_sampled_white_fraction: float = 1.0 / 4.0
    #: Default mu of the pooled residual: so large that every point keeps only
    #: its pool_min_elements brightest elements (docs/lod.md#pooled).
    mu_pooled_white_fraction: float = 1e6
    #: Fewest elements LOD keeps at a point (the brightest): the ambient residual
    #: is scaled by their visible fraction, which needs some.
    min_elements: int = 16
    #: The pooled residual's min_elements: a kept element's one ray is noisier
    #: than the pooled estimate. At least 1: its E_i sets the sampling rate.
    pool_min_elements: int = 2
    #: The pooled residual samples the dropped elements this many times more
    #: sparsely than the sampled residual (docs/lod.md#pooled).
    pool_sparsity: float = 3.0
    #: Points (in Morton order, of one plane orientation) a point's residual
    #: visible fraction is pooled over, and their reach (m), the biweight's R.
    pool_window: int = 513
    pool_reach_m: float = 1.5
    #: A point whose window weighs less than this many points at its own
    #: position is cast again with the sampled residual (docs/lod.md#fallback).
    pool_min_neighbours: float = 4.0
    #: Neighbours pool only if their kept elements' visible fraction is within
    #: this of the point's own (an overhang beside open ground stays dark).
    pool_guide_tolerance: float = 0.25
    #: Still renders (skypoint.light.still_pooled): pixels pool only this far
    #: apart (m), so a shadow edge on a far, metres-wide-pixel wall stays sharp.
    pixel_pool_reach_m: float = 1.0
    #: ... and only on one plane: equal normals, offsets n.x within
    #: pixel_plane_tol_m + pixel_plane_tol_rel * distance (m).
    pixel_plane_tol_m: float = 1e-3
    pixel_plane_tol_rel: float = 1e-4
    #: Linear bins of [0, max E_i] in the plan's histogram: only the bin where
    #: the running sum crosses the allowance is sorted, ~m/64 values.
    plan_bins: int = 64


@dataclass(frozen=True)
class ShadowMapDefaults:
    """GPU visibility by shadow maps (skypoint.gl.gpu_visibility, regions; docs/visibility.md#shadow-maps)."""

    #: Tile size (texels) per sky element and region, and for the sun (sharper:
    #: its shadow edge is the one a viewer sees).
    tile_texels: int = 256
    sun_tile_texels: int = 2048
    #: Sky-map texel (m) a region's tiles are fitted to: tiles of fewer texels
    #: (a power of two, >= 32) where the region is small enough to reach it.
    texel_target_m: float = 0.05
    #: Sky maps per element on average, shared by energy (at least --samples
    #: each): one direction for a whole element misses the shadow edges inside it.
    maps_per_element: float = 4.0
    #: Depth atlas side (texels): 16 x 16 tiles of 256^2, 64 MB of float depth,
    #: within GL 4.3's texture limit (>= 16384).
    atlas_texels: int = 4096
    #: Grid regions (paper §3.2) split until they hold at most this many points
    #: or are this small (m): ~10 cm ground texels for high elements.
    region_max_points: int = 65_536
    region_min_size_m: float = 24.0
    #: ... and while wider than this (m) unless they hold fewer than
    #: region_min_points: tile_texels x texel_target_m, so even a few sparse
    #: points get fine texels (one coarse map for them was the tail error).
    region_max_size_m: float = 12.8
    region_min_points: int = 1
    #: Bias: the receiver moves normal_offset * sin(incidence) texels along its
    #: normal, the test allows slope * tan(incidence) texels and a constant (m).
    normal_offset_texels: float = 0.25
    slope_bias_texels: float = 1.0
    constant_bias_m: float = 2e-3
    #: Plan-grid cells of the per-map triangle culling (one index range a cell).
    buckets: int = 1024


@dataclass(frozen=True)
class HeldOutDefaults:
    """Cause labels of the held-out boxes check (skypoint.samples.heldout, docs/visibility.md#gpu-error)."""

    #: Other geometry within this (m) counts as "near": a few sky-map texels,
    #: where a depth map's texel can hold the other surface instead.
    near_geometry_m: float = 0.5
    #: A point is on a "shadow edge" when at least this share of its
    #: unshadowed sky light comes through partly occluded elements.
    edge_share: float = 0.25


@dataclass(frozen=True)
class StillDefaults:
    """Still renders (skypoint.render.still)."""

    #: Shadow-map regions, near to far from the eye: the paper used 2.
    regions: int = 2
    #: Embree BVH quality: a still casts a few million rays, so a fast build
    #: beats slightly faster rays (skypoint.light.embree.BUILD_QUALITIES).
    bvh_quality: str = "medium"
    #: The LOD `skypoint render` uses unless told: per pixel with the residual
    #: pooled over 5 x 5 pixels where it can pool (raycast, one sample per
    #: element): faster than per polygon and within 0.5/255 of the full image
    #: (bench/still.py); the paper's per-polygon LOD elsewhere.
    lod_granularity: str = "pixel"
    lod_pool: int = 5


@dataclass(frozen=True)
class StreetPathDefaults:
    """The street-level path generator (skypoint.camera.street, `skypoint path`)."""

    #: Plan grid cell (m).
    cell_m: float = 2.0
    #: A walkable cell is at least this far from anything built (m; 6 m wide
    #: streets) and at most max_clearance_m (open country is no street).
    min_clearance_m: float = 3.0
    max_clearance_m: float = 25.0
    #: Cost weight of narrow passages (m): cost per metre 1 + street_width_m / clearance.
    street_width_m: float = 8.0
    #: Without a terrain: built where the top is this far above the ground (m).
    built_height_m: float = 2.0
    #: Without a terrain or floors: the ground is the lowest surface this near (m).
    ground_window_m: float = 60.0
    #: Eye height above the ground and look-ahead along the route (m).
    eye_height_m: float = 1.7
    look_ahead_m: float = 20.0
    #: Longest route used (m), and the margin kept from the model's plan edge (m).
    max_length_m: float = 900.0
    edge_margin_m: float = 15.0
    #: A larger model is planned over its central square this wide (m): at
    #: most 1.4M cells, and the route keeps only max_length_m of its middle.
    max_plan_m: float = 2400.0
    #: Gaussian smoothing of the route (grid cells).
    smoothing_cells: float = 3.0


@dataclass(frozen=True)
class PlayDefaults:
    """The interactive player's controls (skypoint.render.play_camera)."""

    #: Playback speeds [ and ] step through (x the path's fps).
    speeds: tuple[float, ...] = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)
    #: Exposure change per - / = press (stops).
    exposure_step_stops: float = 0.5
    #: Free-flight speed (m/s) and mouse sensitivity (deg per pixel dragged).
    fly_speed_m_s: float = 10.0
    mouse_deg_per_px: float = 0.25
    #: Time keys (, and .): a quarter hour, the step of shadow diagrams; shift: a whole day (same clock time).
    time_step_min: float = 15.0
    #: The T day cycle: simulated minutes per second of wall time (a day in 48 s, slow enough to see shadows move).
    day_cycle_min_per_s: float = 30.0


@dataclass(frozen=True)
class StreamDefaults:
    """Streaming playback and export (skypoint.points.stream): which chunks stay resident."""

    #: Resident point memory when --memory is not given (bytes): well under a
    #: laptop's memory, and with the process's own (imports, GL, frame targets)
    #: under 1.5 GB whatever the database's size.
    memory_bytes: int = 768 * 1024**2
    #: Path frames ahead of the current one whose chunks are prefetched: about
    #: a second at 30 fps, more than one chunk's read takes.
    lookahead_frames: int = 24
    #: Free flight: chunks whose box comes within this distance (m) of the eye
    #: are fetched too, so turning around finds them resident.
    free_radius_m: float = 60.0
    #: A chunk's resident prefix per page is the LOD's need rounded up to a
    #: power of two, at least this many points: small changes of the view then
    #: need no reload.
    min_prefix_points: int = 64


@dataclass(frozen=True)
class ToneMapDefaults:
    """The exposure rule shared by export, play and render (skypoint.points.tonemap)."""

    #: Display value (before sRGB) of a white unshadowed horizontal surface:
    #: below 1 so sunlit white walls keep some headroom.
    white_point: float = 0.8


@dataclass(frozen=True)
class RelightDefaults:
    """The stored sky basis and relighting (skypoint.light.sky_basis, sky_visibility, relight; docs/relight.md)."""

    #: Equal-solid-angle cells of the upper hemisphere: the fewest whose relit light
    #: meets the error budget against converged rays at <= 256 B a point, by the
    #: sweep of bench/relight.py (docs/relight.md#cells).
    cells: int = 1024
    #: Bits a cell's visible fraction is stored in (1, 2, 4 or 8): 2^bits - 1 jittered
    #: rays per cell and point, so the count is exact in its storage (more rays,
    #: dithered down, measured no better: the stratified count's noise is low).
    bits: int = 2
    #: Points per transaction of `skypoint visibility` (a batch: its rays are
    #: cast in sub-blocks of ray_block_points, so memory stays bounded).
    batch_points: int = 65_536
    #: Points whose rays (cells x rays each) are built and cast together:
    #: 1024 x 1024 x 3 rays (half face away on a wall) x 24 B is <= 75 MB of ray buffer.
    ray_block_points: int = 1024
    #: Points per task of the relight kernel: three float32 accumulators of this
    #: many points (1.5 KB) stay in L1 beside one 4 KB table row.
    task_points: int = 128


@dataclass(frozen=True)
class SunHoursDefaults:
    """Sunlight hours (skypoint.light.sunhours, `skypoint sunhours`; docs/sunhours.md)."""

    #: Sample step (min): EN 17037 counts sun in minutes, and the count's error from the step is below one step.
    step_minutes: float = 1.0
    #: Minutes between the shadow rays of a point's grid (bisected where two disagree): a shadow
    #: shorter than this can be missed; docs/sunhours.md#accuracy measures the trade.
    grid_minutes: float = 32.0
    #: Points per chunk: the open3d path's rays (~30 a point, 24 bytes each) stay tens of MB.
    chunk_points: int = 65_536
    #: Altitude (deg) the sun must be above to count: the horizon (EN 17037 allows a higher one).
    min_altitude_deg: float = 0.0


@dataclass(frozen=True)
class StudyDefaults:
    """The shadow study (`export --times`, skypoint.render.study; docs/relight.md#shadow-study)."""

    #: Step between the study's instants when --step is not given: a shadow's edge moves ~4 deg in 15 min.
    step: str = "15min"
    #: Clock text height as a share of the frame's height: two lines take ~1/10 of it, out of the way.
    clock_height_share: float = 1.0 / 30.0
    #: Smallest clock text (px): PIL's default font is still legible at 8 px on a 160 x 96 test frame.
    clock_min_px: int = 8
    #: Gap (px) between the clock's box and the frame's corner, and inside the box around the text.
    clock_margin_px: int = 4


@dataclass(frozen=True)
class FarmDefaults:
    """Colouring batches run as Dask tasks (skypoint.preprocess.farm; docs/farm.md)."""

    #: Seconds to wait for a scheduler (--scheduler) to answer: a live one
    #: answers in milliseconds, and a dead one must be an error within 10 s.
    connect_timeout_s: float = 3.0
    #: Tasks in flight per worker thread: one computing, one whose columns are
    #: already on their way, so a worker never waits for the writer's read.
    tasks_per_thread: int = 2
    #: Seconds to wait for the first worker of a scheduler that has none yet:
    #: workers started beside it (or by a job queue's first slot) join in seconds.
    worker_wait_s: float = 120.0
    #: Reruns of a task that raised (a transient fault: memory, a lost GL
    #: context; a bad input raises again, so once). A worker's death is not
    #: counted here: the scheduler reruns those tasks (distributed's
    #: allowed-failures, 3) and a batch is pure, so a rerun is safe.
    task_retries: int = 1


@dataclass(frozen=True)
class BounceDefaults:
    """Light reflected between surfaces (skypoint.light.bounce; docs/interreflection.md)."""

    #: Bounces a command does when not told (0: direct light only, the paper's):
    #: one bounce closes most of the direct light's shortfall against Radiance
    #: in streets within the 2x-the-direct-colouring budget; a second adds only
    #: rho^2 of the light (docs/interreflection.md#choice, bench/results/bounce.json).
    bounces: int = 1
    #: Most bounces accepted: at the 0.2-0.35 albedo of city surfaces the 9th
    #: bounce carries under 1e-4 of the direct light (rho^8), so more is a typo.
    max_bounces: int = 8
    #: Cosine-weighted gather rays per point or patch (a stratified 16 x 16
    #: grid over the hemisphere): the fewest whose p95 against Radiance meets
    #: the 10 % bound in the townscape (docs/interreflection.md#choice).
    gather_rays: int = 256
    #: Gather rays per surface patch for the bounces between patches (6 x 6; a
    #: patch value is one of many a point's rays average, so fewer rays do).
    patch_rays: int = 36
    #: Target patch size (m): a patch is a sub-triangle of a regular split of
    #: its triangle, small enough to follow sun shadows across a facade.
    patch_spacing_m: float = 1.0
    #: Most patch slots of all triangles together (2 L^2 a triangle; a few
    #: float32 arrays of twice this): the spacing grows until the scene fits.
    max_slots: int = 4_194_304
    #: Most splits of a triangle edge: only patches a ray hits are lit, so a
    #: ground triangle a kilometre long can be split finely.
    max_patch_level: int = 4096
    #: Sky elements of the patches' direct light: the indirect light averages
    #: many patches, so a coarser sky's noise averages out; its bias (light
    #: through a hole in a sphere, tests/core/test_bounce.py) falls as
    #: 1 / elements while the patches' time, the largest part of a bounce's,
    #: grows with it (docs/interreflection.md#choice).
    patch_elements: int = 128
    #: Receivers per cast of gather rays (x gather_rays x 24 bytes of rays).
    chunk_points: int = 32768


SCENE = SceneDefaults()
SKY = SkyDefaults()
SUN = SunDefaults()
POINTS = PointRendererDefaults()
ACQUIRE = AcquireDefaults()
DATABASE = DatabaseDefaults()
PREPROCESS = PreprocessDefaults()
RAYCAST = RaycastDefaults()
LOD = LodDefaults()
HELDOUT = HeldOutDefaults()
SHADOW = ShadowMapDefaults()
STILL = StillDefaults()
STREET_PATH = StreetPathDefaults()
PLAY = PlayDefaults()
TONEMAP = ToneMapDefaults()
RELIGHT = RelightDefaults()
SUNHOURS = SunHoursDefaults()
STUDY = StudyDefaults()
FARM = FarmDefaults()
BOUNCE = BounceDefaults()
STREAM = StreamDefaults()
