"""A street-level flythrough of a city model (`skypoint path`): the camera
path a user needs before `preprocess` when the city came without one.

Vertical rays on a plan grid of CELL metres find what is built (with or
without a separate terrain); free cells with a clearance between
MIN_CLEARANCE and MAX_CLEARANCE, inside the hull of what is built, are open
ground, and those with façades on both sides (within CANYON_REACH in two
opposite directions) are street canyons. The route is the cheapest walk
along the middle of the streets between the ends of the longest route in the
largest canyon network (the largest open area where there is none), or
through the user's --via waypoints in order over the open ground; at most
MAX_LENGTH metres of its middle, planned over at most MAX_PLAN metres. Eyes
sit EYE_HEIGHT above the ground, looking LOOK_AHEAD metres along the street.
Deterministic. A model whose streets have no ground gets ground_tin, a TIN
through the buildings' footprint bases reaching GROUND_REACH times the
model's extent past it, to add to the scene. See docs/cli.md#path.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skypoint import defaults
from skypoint.camera.path import MAX_FAR_OVER_NEAR, CameraPath, make_path
from skypoint.errors import InputError
from skypoint.scene import Scene, make_scene

# the generator's knobs, each explained in defaults.StreetPathDefaults
CELL = defaults.STREET_PATH.cell_m
MIN_CLEARANCE = defaults.STREET_PATH.min_clearance_m
MAX_CLEARANCE = defaults.STREET_PATH.max_clearance_m
STREET_WIDTH = defaults.STREET_PATH.street_width_m
BUILT_HEIGHT = defaults.STREET_PATH.built_height_m
GROUND_WINDOW = defaults.STREET_PATH.ground_window_m
EYE_HEIGHT = defaults.STREET_PATH.eye_height_m
LOOK_AHEAD = defaults.STREET_PATH.look_ahead_m
MAX_LENGTH = defaults.STREET_PATH.max_length_m
EDGE_MARGIN = defaults.STREET_PATH.edge_margin_m
MAX_PLAN = defaults.STREET_PATH.max_plan_m
SMOOTHING_CELLS = defaults.STREET_PATH.smoothing_cells
#: A street canyon cell has façades within this (m) on two opposite sides.
CANYON_REACH = 25.0
#: Directions (over half a turn) searched for the two opposite façades.
CANYON_DIRECTIONS = 8
#: Gaps in the canyon network closed up to this many cells (crossings, short gaps between façades).
CANYON_GAP_CELLS = 2
#: A --via route pays this factor per metre off the canyons.
OFF_STREET_COST = 3.0
#: A --via waypoint on a too-narrow or unreachable spot moves to open ground at most this far (m).
VIA_SNAP = 12.0
#: The ground TIN reaches this many times the model's plan extent past its centre.
GROUND_REACH = 10.0
#: Points on each of the TIN's outer rings (just past the model, and at GROUND_REACH).
GROUND_RING_POINTS = 32
#: Without "ground" triangles: a building's base is its vertices this near its lowest (m).
BASE_BAND = 0.5


@dataclass(frozen=True)
class StreetPath:
    """The path and what it stands on: `ground_missing` is True when most of
    the route has no ground under it in the model, and `ground` is then the
    ground the eyes stand on (ground_tin, to add to the scene); `length` is
    how far the eye travels (m); `canyon` is whether each frame's eye is in a
    street canyon of the plan."""

    path: CameraPath
    length: float
    ground_missing: bool
    ground: Scene | None = None
    canyon: np.ndarray | None = None


def plan_raycaster(scene: Scene):
    """An open3d RaycastingScene of the scene's triangles (local coordinates): the plan's and the street checks' rays."""
    import open3d as o3d

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(scene.vertices.astype(np.float32), scene.triangles.astype(np.uint32))
    return rc


def _vertical(rc, xy: np.ndarray, z: float, up: bool) -> np.ndarray:
    """(N,) height (m) of the first surface from (x, y, z) straight down (or
    up), nan where there is none."""
    import open3d as o3d

    rays = np.zeros((len(xy), 6), np.float32)
    rays[:, :2], rays[:, 2], rays[:, 5] = xy, z, 1.0 if up else -1.0
    t = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
    return np.where(np.isfinite(t), z + t if up else z - t, np.nan)


class _Plan:
    """The plan grid: cells, what is built, where the ground is. It spans
    what is built (EDGE_MARGIN inside its extent), not a ground plane or
    terrain reaching beyond the town."""

    def __init__(self, buildings: Scene, terrain: Scene | None):
        lo, hi = buildings.bounds
        self.low = float(lo[2])
        centre = 0.5 * (lo[:2] + hi[:2])
        lo, hi = lo.copy(), hi.copy()
        lo[:2] = np.maximum(lo[:2], centre - MAX_PLAN / 2)
        hi[:2] = np.minimum(hi[:2], centre + MAX_PLAN / 2)
        self.top = float(hi[2] if terrain is None else max(hi[2], terrain.bounds[1, 2])) + 10.0
        self.terrain = terrain
        self._rc = plan_raycaster(buildings)
        self._ground_rc = self._rc if terrain is None else plan_raycaster(terrain)
        if terrain is not None:   # a buildings-only mesh: its extent is the built area
            self._grid(lo[0], hi[0], lo[1], hi[1], EDGE_MARGIN)
            bx, by = hi[0] - lo[0], hi[1] - lo[1]
        else:                     # the mesh may hold ground reaching beyond the town
            self._grid(lo[0], hi[0], lo[1], hi[1], 0.0)
            if not self.built.any():
                raise InputError("nothing built in the model (no surface more than "
                                 f"{BUILT_HEIGHT:.0f} m above the ground)", _source(buildings))
            x, y = self.gx[self.built], self.gy[self.built]
            self._grid(x.min(), x.max(), y.min(), y.max(), EDGE_MARGIN)
            bx, by = x.max() - x.min(), y.max() - y.min()
        if self.gx.shape[0] < 3 or self.gx.shape[1] < 3:
            raise InputError(f"the built area ({bx:.0f} x {by:.0f} m) is too small for a street path (at least "
                             f"{2 * EDGE_MARGIN + 3 * CELL:.0f} m a side)", _source(buildings))

    def _grid(self, x0: float, x1: float, y0: float, y1: float, margin: float) -> None:
        """Cast the grid over [x0, x1] x [y0, y1] shrunk by margin."""
        xs = np.arange(x0 + margin, x1 - margin, CELL)
        ys = np.arange(y0 + margin, y1 - margin, CELL)
        self.gx, self.gy = np.meshgrid(xs, ys, indexing="xy")
        xy = np.column_stack([self.gx.ravel(), self.gy.ravel()])
        down = _vertical(self._rc, xy, self.top, up=False).reshape(self.gx.shape)
        if self.terrain is None:
            from scipy.ndimage import minimum_filter

            below = _vertical(self._rc, xy, self.low - 10.0, up=True).reshape(self.gx.shape)
            # the ground: a surface below the first one from above (a floor,
            # or the model's ground under a roof), else -- one surface only:
            # a street, or a roof without a floor -- the lowest first surface
            # from above within GROUND_WINDOW (the streets around it), or the
            # model's lowest point where nothing is
            top_z = np.where(np.isfinite(down), down, self.low)
            nearby = minimum_filter(top_z, size=int(GROUND_WINDOW / CELL) | 1, mode="nearest")
            two = np.isfinite(below) & (below < top_z - 0.01)
            ground = np.where(two, below, nearby)
            self.built = np.isfinite(down) & (down - ground > BUILT_HEIGHT)
            self.has_ground = np.isfinite(down) & ~self.built  # open cells whose ground is in the model
            self.open_ok = np.ones(self.gx.shape, bool)
        else:
            self.built = np.isfinite(down)
            self.open_ok = np.isfinite(_vertical(self._ground_rc, xy, self.top, up=False)).reshape(self.gx.shape)
            self.has_ground = self.open_ok

    def ground_height(self, xy: np.ndarray) -> np.ndarray:
        """(N,) ground height (m) under plan points on open ground: the terrain's,
        else the model's first surface from above there (its streets, or
        something lower than BUILT_HEIGHT), else its lowest point."""
        z = _vertical(self._ground_rc, xy, self.top, up=False)
        if self.terrain is None:
            return np.where(np.isfinite(z), z, self.low)
        return np.where(np.isfinite(z), z, np.nanmedian(z) if np.isfinite(z).any() else self.low)


def _source(scene: Scene) -> str | None:
    return ", ".join(scene.sources) if scene.sources else None


def _inside_hull(plan: _Plan) -> np.ndarray:
    """(H, W) bool: cells inside the convex hull of what is built (the
    model's footprint hull), so no route runs past the model's edge."""
    from scipy.spatial import Delaunay, QhullError

    pts = np.column_stack([plan.gx[plan.built], plan.gy[plan.built]])
    try:
        hull = Delaunay(pts)
    except (QhullError, ValueError):   # what is built lies on a line: no hull, keep the grid
        return np.ones(plan.gx.shape, bool)
    cells = np.column_stack([plan.gx.ravel(), plan.gy.ravel()])
    return (hull.find_simplex(cells) >= 0).reshape(plan.gx.shape)


def canyon_cells(built: np.ndarray, reach: float = CANYON_REACH) -> np.ndarray:
    """(H, W) bool: open cells with something built within `reach` metres in
    two opposite directions (one of CANYON_DIRECTIONS across the street),
    marched on the plan raster."""
    n = int(np.ceil(reach / CELL))
    h, w = built.shape
    pad = np.zeros((h + 2 * n, w + 2 * n), bool)
    pad[n:n + h, n:n + w] = built
    out = np.zeros(built.shape, bool)
    for a in np.arange(CANYON_DIRECTIONS) * np.pi / CANYON_DIRECTIONS:
        both = np.ones(built.shape, bool)
        for sign in (1.0, -1.0):
            hit = np.zeros(built.shape, bool)
            for k in range(1, n + 1):
                dx = int(round(sign * k * np.cos(a)))
                dy = int(round(sign * k * np.sin(a)))
                hit |= pad[n + dy:n + dy + h, n + dx:n + dx + w]
            both &= hit
        out |= both
    return out & ~built


@dataclass(frozen=True)
class _Streets:
    """The plan's open ground as a graph: `free` the walkable cells (the
    largest connected open area inside the footprint hull), `canyon` those of
    them in street canyons, `clearance` (m) to anything built."""

    plan: _Plan
    clearance: np.ndarray
    free: np.ndarray
    canyon: np.ndarray

    def graph(self, mask: np.ndarray, off_street: float = 1.0):
        """(csr graph over the cells of `mask`, (M, 2) their plan points,
        (H, W) cell -> node index or -1): 8-neighbour steps costing
        1 + STREET_WIDTH / clearance per metre (the middle of the street is
        cheapest), times `off_street` off the canyons."""
        from scipy.sparse import coo_matrix

        idx = -np.ones(mask.shape, np.int64)
        idx[mask] = np.arange(mask.sum())
        src, dst, wt = [], [], []
        h, wd = mask.shape
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            # cell (y, x) and its neighbour (y + dy, x + dx), both inside the grid
            ra, ca = slice(0, h - dy), slice(max(0, -dx), wd - max(0, dx))
            rb, cb = slice(dy, h), slice(max(0, dx), wd - max(0, -dx))
            both = mask[ra, ca] & mask[rb, cb]
            src.append(idx[ra, ca][both])
            dst.append(idx[rb, cb][both])
            narrow = np.minimum(self.clearance[ra, ca], self.clearance[rb, cb])[both]
            street = (self.canyon[ra, ca] & self.canyon[rb, cb])[both]
            wt.append(CELL * np.hypot(dx, dy) * (1.0 + STREET_WIDTH / narrow) * np.where(street, 1.0, off_street))
        src, dst, wt = np.concatenate(src), np.concatenate(dst), np.concatenate(wt)
        m = int(mask.sum())
        graph = coo_matrix((np.concatenate([wt, wt]), (np.concatenate([src, dst]), np.concatenate([dst, src]))),
                           shape=(m, m)).tocsr()
        return graph, np.column_stack([self.plan.gx[mask], self.plan.gy[mask]]), idx


def _largest(mask: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    lab, n = ndimage.label(mask, structure=np.ones((3, 3)))
    if n == 0:
        return mask
    return lab == np.argmax(np.bincount(lab.ravel())[1:]) + 1


def open_streets(plan: _Plan, source: str | None = None) -> _Streets:
    """The plan's _Streets."""
    from scipy import ndimage

    clearance = ndimage.distance_transform_edt(~plan.built) * CELL
    free = (clearance >= MIN_CLEARANCE) & (clearance <= MAX_CLEARANCE) & plan.open_ok & _inside_hull(plan)
    if not free.any():
        raise InputError(f"no open ground {2 * MIN_CLEARANCE:.0f} m wide for a street path", source)
    free = _largest(free)
    canyon = canyon_cells(plan.built)
    if CANYON_GAP_CELLS:
        canyon = ndimage.binary_closing(canyon, np.ones((3, 3), bool), iterations=CANYON_GAP_CELLS,
                                        border_value=0)
    return _Streets(plan, clearance, free, canyon & free)


def _walk(pred: np.ndarray, a: int, b: int) -> list[int]:
    """The nodes from a to b along dijkstra's predecessors (from a)."""
    route = [b]
    while route[-1] != a:
        route.append(int(pred[route[-1]]))
    return route[::-1]


def _farthest(d: np.ndarray) -> int:
    return int(np.argmax(np.where(np.isfinite(d), d, -1)))


def _longest(streets: _Streets, mask: np.ndarray) -> np.ndarray:
    """(M, 2) plan points of the longest route within `mask` (the two ends of
    a double sweep from its widest place)."""
    from scipy.sparse.csgraph import dijkstra

    graph, cells, _ = streets.graph(mask)
    start = int(np.argmax(streets.clearance[mask]))
    a = _farthest(dijkstra(graph, indices=start))
    d, pred = dijkstra(graph, indices=a, return_predecessors=True)
    return cells[_walk(pred, a, _farthest(d))]


def _length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def _via_cells(streets: _Streets, via: np.ndarray, source: str | None) -> list[tuple[int, int]]:
    """The free cell (row, col) of each waypoint; a waypoint outside the
    model, inside a building or away from the open ground is an InputError
    naming it."""
    plan = streets.plan
    x0, y0 = plan.gx[0, 0], plan.gy[0, 0]
    h, w = plan.gx.shape
    hull = _inside_hull(plan)
    fy, fx = np.nonzero(streets.free)
    out = []
    for k, (x, y) in enumerate(via, start=1):
        name = f"waypoint {k} ({x:.1f},{y:.1f})"
        c, r = int(round((x - x0) / CELL)), int(round((y - y0) / CELL))
        if not (0 <= r < h and 0 <= c < w) or not hull[r, c]:
            raise InputError(f"--via {name} is outside the model", source)
        if plan.built[r, c]:
            raise InputError(f"--via {name} is inside a building", source)
        d = np.hypot(fx - c, fy - r) * CELL
        j = int(np.argmin(d))
        if d[j] > VIA_SNAP:
            raise InputError(f"--via {name} is not within {VIA_SNAP:.0f} m of open ground "
                             f"{2 * MIN_CLEARANCE:.0f} m wide", source)
        out.append((int(fy[j]), int(fx[j])))
    return out


def street_route(plan: _Plan, max_length: float = MAX_LENGTH, source: str | None = None,
                 via: np.ndarray | None = None) -> tuple[np.ndarray, list[int]]:
    """((M, 2) plan points (m) of the route, CELL apart; the indices in it of
    the --via waypoints). Without `via`: the longest route along the street
    canyons (the longest along open ground where the canyons give less
    than LOOK_AHEAD), its middle max_length metres. With `via` ((K, 2) plan
    points): the cheapest routes over the open ground between them in order
    (from the only one to the farthest canyon cell)."""
    from scipy.sparse.csgraph import dijkstra

    streets = open_streets(plan, source)
    if via is None or len(via) == 0:
        pts = np.zeros((0, 2))
        if streets.canyon.any():
            pts = _longest(streets, _largest(streets.canyon))
        if _length(pts) < LOOK_AHEAD + CELL:   # no street canyon long enough: the open ground
            pts = _longest(streets, streets.free)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        if along[-1] > max_length:        # keep the middle max_length metres
            mid = along[-1] / 2
            pts = pts[(along >= mid - max_length / 2) & (along <= mid + max_length / 2)]
        if along[-1] < LOOK_AHEAD + CELL:   # the eye needs room to look LOOK_AHEAD along it
            raise InputError(f"the open ground is too small for a street path (its longest route is "
                             f"{along[-1]:.0f} m; at least {LOOK_AHEAD + CELL:.0f} m needed)", source)
        return pts, []
    rc = _via_cells(streets, np.asarray(via, np.float64).reshape(-1, 2), source)
    graph, cells, idx = streets.graph(streets.free, OFF_STREET_COST)
    nodes = [int(idx[r, c]) for r, c in rc]
    if len(nodes) == 1:
        d = dijkstra(graph, indices=nodes[0])
        ends = np.nonzero(streets.canyon[streets.free])[0]
        far = int(ends[np.argmax(np.where(np.isfinite(d[ends]), d[ends], -1))]) if len(ends) else _farthest(d)
        nodes.append(far)
    route, marks = [nodes[0]], [0]
    for a, b in zip(nodes[:-1], nodes[1:]):
        if a != b:
            _, pred = dijkstra(graph, indices=a, return_predecessors=True)
            route += _walk(pred, a, b)[1:]
        marks.append(len(route) - 1)
    pts = cells[route]
    if _length(pts) < LOOK_AHEAD + CELL:
        raise InputError(f"the --via route is {_length(pts):.0f} m long; a street path needs at least "
                         f"{LOOK_AHEAD + CELL:.0f} m", source)
    return pts, marks[:len(via)]


def _smooth(route: np.ndarray, pins: list[int], plan: _Plan) -> np.ndarray:
    """The route smoothed over SMOOTHING_CELLS, still through its pinned
    points, and not cutting a corner into cells nearer than MIN_CLEARANCE to
    anything built (there it is moved back towards the route)."""
    from scipy import ndimage

    pts = ndimage.gaussian_filter1d(route, sigma=SMOOTHING_CELLS, axis=0, mode="nearest")
    k = np.arange(len(route))
    for i in pins:   # a bump that moves the smoothed route back onto the waypoint
        pts += (route[i] - pts[i]) * np.exp(-0.5 * ((k - i) / (2 * SMOOTHING_CELLS)) ** 2)[:, None]
    clearance = ndimage.distance_transform_edt(~plan.built) * CELL
    for _ in range(8):
        c = np.clip(np.round((pts[:, 0] - plan.gx[0, 0]) / CELL).astype(int), 0, plan.gx.shape[1] - 1)
        r = np.clip(np.round((pts[:, 1] - plan.gy[0, 0]) / CELL).astype(int), 0, plan.gy.shape[0] - 1)
        bad = clearance[r, c] < MIN_CLEARANCE
        if not bad.any():
            break
        bad = ndimage.binary_dilation(bad, iterations=int(SMOOTHING_CELLS))
        pts[bad] = 0.5 * (pts[bad] + route[bad])
    return pts


def street_path(buildings: Scene, terrain: Scene | None = None, frames: int = 300,
                resolution: tuple[int, int] = (1280, 720), fov_y: float = 60.0, fps: float = 30.0,
                near: float = 0.3, far: float | None = None, via: np.ndarray | None = None) -> StreetPath:
    """A StreetPath of `frames` frames along street_route through `buildings`
    (standing on `terrain`, else on the model's own ground, else on
    ground_tin); `via`: (K, 2) waypoints in the scene's world coordinates
    (the scene's origin is subtracted). The eye looks along the street: at
    the point LOOK_AHEAD away in the direction of the route over the next
    LOOK_AHEAD / 2. far defaults to the diagonal of the terrain (or of the
    ground TIN), else of the model (at most camera_path.MAX_FAR_OVER_NEAR * near)."""
    if frames < 2:
        raise InputError(f"a street path needs at least 2 frames, got {frames}")
    source = _source(buildings)
    if via is not None:
        origin = np.asarray(getattr(buildings, "origin", (0.0, 0.0, 0.0)), np.float64)
        via = np.asarray(via, np.float64).reshape(-1, 2) - origin[:2]
    plan = _Plan(buildings, terrain)
    route, pins = street_route(plan, source=source, via=via)
    pts = _smooth(route, pins, plan)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    total = along[-1]
    # a --via route is walked to its last waypoint; the longest route stops
    # LOOK_AHEAD short of its end, so the eye always has street ahead
    s = np.linspace(0.0, total if pins else max(total - LOOK_AHEAD, 0.0), frames)

    def at(u):
        u = np.clip(u, 0.0, total)
        return np.column_stack([np.interp(u, along, pts[:, 0]), np.interp(u, along, pts[:, 1])])

    eye_xy = at(s)
    a = np.minimum(s, total - LOOK_AHEAD / 2)
    heading = at(a + LOOK_AHEAD / 2) - at(a)
    heading /= np.maximum(np.linalg.norm(heading, axis=1, keepdims=True), 1e-9)
    tgt_xy = eye_xy + LOOK_AHEAD * heading
    # the route's cells: on most of them, is there ground in the model?
    cx = np.clip(np.round((route[:, 0] - plan.gx[0, 0]) / CELL).astype(int), 0, plan.gx.shape[1] - 1)
    cy = np.clip(np.round((route[:, 1] - plan.gy[0, 0]) / CELL).astype(int), 0, plan.gy.shape[0] - 1)
    missing = terrain is None and float(plan.has_ground[cy, cx].mean()) < 0.5
    ground = ground_tin(buildings) if missing else None
    z = (plan.ground_height(eye_xy) if ground is None else tin_height(ground, eye_xy)) + EYE_HEIGHT
    eyes = np.column_stack([eye_xy, z])
    targets = np.column_stack([tgt_xy, z])
    if far is None:
        lo, hi = (buildings if terrain is None and ground is None else terrain or ground).bounds
        far = min(float(np.linalg.norm(hi - lo)), MAX_FAR_OVER_NEAR * near)  # what a path file may hold
    ex = np.clip(np.round((eye_xy[:, 0] - plan.gx[0, 0]) / CELL).astype(int), 0, plan.gx.shape[1] - 1)
    ey = np.clip(np.round((eye_xy[:, 1] - plan.gy[0, 0]) / CELL).astype(int), 0, plan.gy.shape[0] - 1)
    canyon = canyon_cells(plan.built)[ey, ex]
    path = make_path(eyes, targets, resolution, fov_y=fov_y, near=near, far=far, fps=fps)
    return StreetPath(path, float(np.linalg.norm(np.diff(eyes, axis=0), axis=1).sum()), missing, ground, canyon)


def footprint_bases(buildings: Scene) -> np.ndarray:
    """(N, 3) the buildings' footprint bases: the vertices of their "ground"
    triangles with nothing of the model below them (a building part standing
    on another has its ground face on the other's roof), else -- a model
    without ground faces -- each connected part's vertices within BASE_BAND
    of its lowest; one point per plan position (the lowest)."""
    v, t = buildings.vertices, buildings.triangles
    import open3d as o3d

    groups = [k for k, name in enumerate(buildings.group_names) if name.lower() == "ground"]
    ground = np.isin(buildings.group, groups)
    if ground.any():
        c = v[t[ground]].mean(axis=1)
        rc = plan_raycaster(buildings)

        rays = np.zeros((len(c), 6), np.float32)
        rays[:, :3] = c - [0.0, 0.0, 0.05]
        rays[:, 5] = -1.0
        hit = np.isfinite(rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy())
        keep = np.unique(t[ground][~hit].ravel()) if (~hit).any() else np.unique(t[ground].ravel())
        pts = v[keep]
    else:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]]])
        g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(v), len(v)))
        _, lab = connected_components(g, directed=False)
        used = np.zeros(len(v), bool)
        used[t.ravel()] = True
        low = np.full(lab.max() + 1, np.inf)
        np.minimum.at(low, lab[used], v[used, 2])
        pts = v[used & (v[:, 2] <= low[lab] + BASE_BAND)]
    key = np.round(pts[:, :2] / 0.01).astype(np.int64)
    order = np.lexsort((pts[:, 2], key[:, 1], key[:, 0]))
    key, pts = key[order], pts[order]
    first = np.ones(len(pts), bool)
    first[1:] = np.any(key[1:] != key[:-1], axis=1)
    return pts[first]


def ground_tin(buildings: Scene, reach: float = GROUND_REACH) -> Scene:
    """Ground for a model without any: the Delaunay TIN through its
    footprint_bases and two rings of GROUND_RING_POINTS points, one just past
    the model and one `reach` times its plan extent from its centre, each at
    the height of the nearest base (so nothing below the horizon is empty);
    its triangles face up. A Scene of one "ground" group."""
    from scipy.spatial import Delaunay, cKDTree

    base = footprint_bases(buildings)
    lo, hi = buildings.bounds
    centre = 0.5 * (lo[:2] + hi[:2])
    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], CELL))
    a = np.arange(GROUND_RING_POINTS) * 2 * np.pi / GROUND_RING_POINTS
    ring = np.column_stack([np.cos(a), np.sin(a)])
    far_xy = np.concatenate([centre + extent * ring, centre + reach * extent * ring])
    _, near_i = cKDTree(base[:, :2]).query(far_xy)
    pts = np.concatenate([base, np.column_stack([far_xy, base[near_i, 2]])])
    tri = Delaunay(pts[:, :2]).simplices.astype(np.int64)
    p = pts[tri]
    nz = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    tri = tri[np.abs(nz) > 1e-9]
    flip = nz[np.abs(nz) > 1e-9] < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    scene = make_scene(pts, tri, material_names=("ground",), source="ground")
    return scene


def tin_height(ground: Scene, xy: np.ndarray) -> np.ndarray:
    """(N,) the height of a ground_tin (a TIN over the plane) under plan points."""
    from scipy.interpolate import LinearNDInterpolator

    f = LinearNDInterpolator(ground.vertices[:, :2], ground.vertices[:, 2])
    z = f(xy)
    return np.where(np.isfinite(z), z, float(np.median(ground.vertices[:, 2])))


def ground_obj(ground: Scene) -> str:
    """ground_tin as the text of a Wavefront OBJ (one 'ground' group, no
    material file: the default albedo)."""
    lines = ["# ground through the buildings' footprint bases, for a city model without one (skypoint path)",
             "g ground"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in ground.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ground.triangles]
    return "\n".join(lines) + "\n"


def ground_file_for(path_file: str | Path) -> Path:
    """Where `skypoint path` writes the ground: beside the path, PATH_ground.obj."""
    p = Path(path_file)
    return p.with_name(p.stem + "_ground.obj")
