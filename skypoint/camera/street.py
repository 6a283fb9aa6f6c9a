"""A street-level flythrough of a city model (`skypoint path`): the camera
path a user needs before `preprocess` when the city came without one.

Vertical rays on a plan grid of CELL metres find what is built (with or
without a separate terrain); free cells with a clearance between
MIN_CLEARANCE and MAX_CLEARANCE are street. The route is the cheapest walk
along the middle of the streets between the ends of the longest route in the
largest open area, at most MAX_LENGTH metres of its middle, planned over at
most MAX_PLAN metres; eyes sit EYE_HEIGHT above the ground, looking
LOOK_AHEAD metres along it. Deterministic. A model whose streets have no
ground gets flat_ground, a plane to add to the scene. See docs/cli.md#path.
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


@dataclass(frozen=True)
class StreetPath:
    """The path and what it stands on: `ground_missing` is True when most of
    the route has no ground under it in the model (add flat_ground to the
    scene); `length` is how far the eye travels (m)."""

    path: CameraPath
    length: float
    ground_missing: bool


def _raycaster(scene: Scene):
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
        self._rc = _raycaster(buildings)
        self._ground_rc = self._rc if terrain is None else _raycaster(terrain)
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


def street_route(plan: _Plan, max_length: float = MAX_LENGTH, source: str | None = None) -> np.ndarray:
    """(M, 2) plan points (m) of the route through open ground, CELL apart."""
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    clearance = ndimage.distance_transform_edt(~plan.built) * CELL
    free = (clearance >= MIN_CLEARANCE) & (clearance <= MAX_CLEARANCE) & plan.open_ok
    lab, n = ndimage.label(free, structure=np.ones((3, 3)))
    if n == 0:
        raise InputError(f"no open ground {2 * MIN_CLEARANCE:.0f} m wide for a street path", source)
    free = lab == np.argmax(np.bincount(lab.ravel())[1:]) + 1   # the largest connected open area
    idx = -np.ones(free.shape, np.int64)
    idx[free] = np.arange(free.sum())
    src, dst, w = [], [], []
    h, wd = free.shape
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        # cell (y, x) and its neighbour (y + dy, x + dx), both inside the grid
        ra, ca = slice(0, h - dy), slice(max(0, -dx), wd - max(0, dx))
        rb, cb = slice(dy, h), slice(max(0, dx), wd - max(0, -dx))
        both = free[ra, ca] & free[rb, cb]
        src.append(idx[ra, ca][both])
        dst.append(idx[rb, cb][both])
        narrow = np.minimum(clearance[ra, ca], clearance[rb, cb])[both]
        w.append(CELL * np.hypot(dx, dy) * (1.0 + STREET_WIDTH / narrow))
    src, dst, w = np.concatenate(src), np.concatenate(dst), np.concatenate(w)
    m = int(free.sum())
    graph = coo_matrix((np.concatenate([w, w]), (np.concatenate([src, dst]), np.concatenate([dst, src]))),
                       shape=(m, m)).tocsr()
    cells = np.column_stack([plan.gx[free], plan.gy[free]])
    start = int(np.argmax(clearance[free]))             # the widest open place
    d = dijkstra(graph, indices=start)
    a = int(np.argmax(np.where(np.isfinite(d), d, -1)))
    d, pred = dijkstra(graph, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(d), d, -1)))
    route = [b]
    while route[-1] != a:
        route.append(int(pred[route[-1]]))
    pts = cells[route[::-1]]
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    if along[-1] > max_length:        # keep the middle max_length metres
        mid = along[-1] / 2
        pts = pts[(along >= mid - max_length / 2) & (along <= mid + max_length / 2)]
    if along[-1] < LOOK_AHEAD + CELL:   # the eye needs room to look LOOK_AHEAD along it
        raise InputError(f"the open ground is too small for a street path (its longest route is "
                         f"{along[-1]:.0f} m; at least {LOOK_AHEAD + CELL:.0f} m needed)", source)
    return pts


def street_path(buildings: Scene, terrain: Scene | None = None, frames: int = 300,
                resolution: tuple[int, int] = (1280, 720), fov_y: float = 60.0, fps: float = 30.0,
                near: float = 0.3, far: float | None = None) -> StreetPath:
    """A StreetPath of `frames` frames along street_route through `buildings`
    (standing on `terrain`, else on the model's own ground or its lowest
    point); far defaults to the diagonal of the terrain, else of the model
    (at most camera_path.MAX_FAR_OVER_NEAR * near)."""
    from scipy.ndimage import gaussian_filter1d

    if frames < 2:
        raise InputError(f"a street path needs at least 2 frames, got {frames}")
    plan = _Plan(buildings, terrain)
    route = street_route(plan, source=_source(buildings))
    pts = gaussian_filter1d(route, sigma=SMOOTHING_CELLS, axis=0, mode="nearest")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    total = along[-1]
    s = np.linspace(0.0, max(total - LOOK_AHEAD, 0.0), frames)
    eye_xy = np.column_stack([np.interp(s, along, pts[:, 0]), np.interp(s, along, pts[:, 1])])
    tgt_xy = np.column_stack([np.interp(s + LOOK_AHEAD, along, pts[:, 0]),
                              np.interp(s + LOOK_AHEAD, along, pts[:, 1])])
    z = plan.ground_height(eye_xy) + EYE_HEIGHT
    eyes = np.column_stack([eye_xy, z])
    targets = np.column_stack([tgt_xy, z])
    if far is None:
        lo, hi = (buildings if terrain is None else terrain).bounds
        far = min(float(np.linalg.norm(hi - lo)), MAX_FAR_OVER_NEAR * near)  # what a path file may hold
    # the route's cells: on most of them, is there ground in the model?
    cx = np.clip(np.round((route[:, 0] - plan.gx[0, 0]) / CELL).astype(int), 0, plan.gx.shape[1] - 1)
    cy = np.clip(np.round((route[:, 1] - plan.gy[0, 0]) / CELL).astype(int), 0, plan.gy.shape[0] - 1)
    missing = terrain is None and float(plan.has_ground[cy, cx].mean()) < 0.5
    path = make_path(eyes, targets, resolution, fov_y=fov_y, near=near, far=far, fps=fps)
    return StreetPath(path, float(np.linalg.norm(np.diff(eyes, axis=0), axis=1).sum()), missing)


def flat_ground(buildings: Scene, margin: float = 0.0) -> Scene:
    """The plane z = the model's lowest point under its whole plan (grown by
    `margin` metres), facing up, as a Scene of two triangles."""
    lo, hi = buildings.bounds
    x0, y0, x1, y1, z = lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin, lo[2]
    v = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], np.float64)
    return make_scene(v, [[0, 1, 2], [0, 2, 3]], material_names=("ground",), source="ground")


def ground_obj(ground: Scene) -> str:
    """flat_ground as the text of a Wavefront OBJ (one 'ground' group, no
    material file: the default albedo)."""
    lines = ["# flat ground under a city model without one (skypoint path)", "g ground"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in ground.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ground.triangles]
    return "\n".join(lines) + "\n"


def ground_file_for(path_file: str | Path) -> Path:
    """Where `skypoint path` writes the flat ground: beside the path, PATH_ground.obj."""
    p = Path(path_file)
    return p.with_name(p.stem + "_ground.obj")
