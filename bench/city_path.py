"""A street-level camera path through a real city model, for benchmarks.

The path follows open ground: building footprints are found by casting
vertical rays at the building mesh on a plan grid, the clearance of every free
cell is its distance to the nearest footprint, and the route is the cheapest
walk (cost per metre 1 + STREET_WIDTH / clearance, so it keeps to the middle
of wide streets) between the two ends of the longest such route in the tile
(a double sweep of Dijkstra). Eyes sit EYE_HEIGHT above the terrain, looking
LOOK_AHEAD metres along the route. Deterministic: no random choice.

    python bench/city_path.py --out city_path.json [--frames 300] [--check DIR]
        [--scene BUILDINGS.obj ... [--terrain TERRAIN.obj ...]]

writes the path JSON (for `skypoint render`, `skypoint preprocess`,
`bench/paper.py --path`); --check writes a few frames' ID buffers as PNG.
Default: Den Haag's buildings and terrain. Another city: its building
files as --scene, its terrain as --terrain; without a terrain the ground is
taken flat at the lowest point of the buildings and written beside the path
as OUT_ground.obj, to be added to the scene (else the street shows the sky's
black ground below the horizon):

    python bench/city_path.py --scene ../shared/data/cities/ingolstadt/ingolstadt.obj \
        --out ing_path.json --frames 60 --resolution 512 384
    skypoint preprocess ../shared/data/cities/ingolstadt/ingolstadt.obj ing_path_ground.obj \
        --path ing_path.json --sky samples/skies/clear_sun.toml --db ing.skydb
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DENHAAG = REPO.parent / "shared" / "data" / "cities" / "denhaag"
DENHAAG_FILES = (DENHAAG / "denhaag.obj", DENHAAG / "denhaag_terrain.obj")

CELL = 2.0            # plan grid (m)
MIN_CLEARANCE = 3.0   # a walkable cell is this far from any footprint (m): 6 m wide streets
STREET_WIDTH = 8.0    # cost weight of narrow passages (m)
EYE_HEIGHT = 1.7      # m above the terrain
LOOK_AHEAD = 20.0     # m along the route
MAX_LENGTH = 900.0    # longest route used (m); 300 frames at 3 m per frame
EDGE_MARGIN = 15.0    # m kept from the building tile's edge


def _raycaster(vertices: np.ndarray, triangles: np.ndarray):
    import open3d as o3d

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(vertices.astype(np.float32), triangles.astype(np.uint32))
    return rc


class FlatGround:
    """A terrain for a model without one: the plane z = `height` over the
    buildings' plan extent (two triangles), for street_route and city_path."""

    def __init__(self, buildings, height: float | None = None):
        lo, hi = buildings.vertices.min(axis=0), buildings.vertices.max(axis=0)
        z = float(lo[2]) if height is None else float(height)
        self.vertices = np.array([[lo[0], lo[1], z], [hi[0], lo[1], z], [hi[0], hi[1], z], [lo[0], hi[1], z]])
        self.triangles = np.array([[0, 1, 2], [0, 2, 3]])

    def write_obj(self, path: Path) -> None:
        """The plane as a Wavefront OBJ (facing up, one 'ground' group)."""
        lines = ["# flat ground for a city model without terrain (bench/city_path.py)", "g ground"]
        lines += [f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in self.vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in self.triangles]
        path.write_text("\n".join(lines) + "\n")


def _down(rc, xy: np.ndarray, top: float) -> np.ndarray:
    """(N,) height (m) of the first surface below (x, y, top), nan if none."""
    import open3d as o3d

    rays = np.zeros((len(xy), 6), np.float32)
    rays[:, :2], rays[:, 2], rays[:, 5] = xy, top, -1.0
    t = rc.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    return np.where(np.isfinite(t), top - t, np.nan)


def street_route(buildings, terrain, max_length: float = MAX_LENGTH) -> np.ndarray:
    """(M, 2) plan points (m) of the route through open ground, CELL apart."""
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    lo, hi = buildings.vertices.min(axis=0), buildings.vertices.max(axis=0)
    xs = np.arange(lo[0] + EDGE_MARGIN, hi[0] - EDGE_MARGIN, CELL)
    ys = np.arange(lo[1] + EDGE_MARGIN, hi[1] - EDGE_MARGIN, CELL)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    top = float(max(hi[2], terrain.vertices[:, 2].max())) + 10.0
    built = np.isfinite(_down(_raycaster(buildings.vertices, buildings.triangles), xy, top)).reshape(gx.shape)
    ground = np.isfinite(_down(_raycaster(terrain.vertices, terrain.triangles), xy, top)).reshape(gx.shape)
    clearance = ndimage.distance_transform_edt(~built) * CELL
    free = (clearance >= MIN_CLEARANCE) & ground
    # the largest connected open area
    lab, n = ndimage.label(free, structure=np.ones((3, 3)))
    if n == 0:
        raise ValueError("no open ground wide enough for a street path")
    free = lab == np.argmax(np.bincount(lab.ravel())[1:]) + 1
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
    cells = np.column_stack([gx[free], gy[free]])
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
        keep = (along >= mid - max_length / 2) & (along <= mid + max_length / 2)
        pts = pts[keep]
    return pts


def city_path(buildings, terrain, frames: int = 300, resolution=(1280, 720), fov_y: float = 60.0,
              near: float = 0.3, far: float | None = None):
    """A CameraPath of `frames` frames along street_route, eyes EYE_HEIGHT
    above the terrain; far defaults to the tile's diagonal."""
    from scipy.ndimage import gaussian_filter1d

    from skypoint.camera_path import make_path

    pts = gaussian_filter1d(street_route(buildings, terrain), sigma=3.0, axis=0, mode="nearest")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    total = along[-1]
    s = np.linspace(0.0, total - LOOK_AHEAD, frames)
    eye_xy = np.column_stack([np.interp(s, along, pts[:, 0]), np.interp(s, along, pts[:, 1])])
    tgt_xy = np.column_stack([np.interp(s + LOOK_AHEAD, along, pts[:, 0]), np.interp(s + LOOK_AHEAD, along, pts[:, 1])])
    rc = _raycaster(terrain.vertices, terrain.triangles)
    top = float(terrain.vertices[:, 2].max()) + 10.0
    z = _down(rc, eye_xy, top)
    z = np.where(np.isfinite(z), z, np.nanmedian(z)) + EYE_HEIGHT
    eyes = np.column_stack([eye_xy, z])
    targets = np.column_stack([tgt_xy, z])
    if far is None:
        lo, hi = terrain.vertices.min(axis=0), terrain.vertices.max(axis=0)
        far = float(np.linalg.norm(hi - lo))
    return make_path(eyes, targets, resolution, fov_y=fov_y, near=near, far=far)


def city_workload(building_files, terrain_files=(), frames: int = 300, resolution=(1280, 720)):
    """(scene, path, sky_toml, terrain): the scene of the building and terrain
    files, the street path, the boxes sample's clear sky (471 elements) and
    the terrain the path stands on (a FlatGround without terrain files: not
    in the scene; FlatGround.write_obj writes it)."""
    from skypoint.samples.boxes import SKY_TOML
    from skypoint.scene import load_scene

    buildings = load_scene(list(building_files))
    terrain = load_scene(list(terrain_files)) if terrain_files else FlatGround(buildings)
    scene = load_scene(list(building_files) + list(terrain_files))
    return scene, city_path(buildings, terrain, frames, resolution), SKY_TOML, terrain


def denhaag_workload(frames: int = 300, resolution=(1280, 720)):
    """city_workload of Den Haag's buildings and terrain."""
    return city_workload(DENHAAG_FILES[:1], DENHAAG_FILES[1:], frames, resolution)[:3]


def check_frames(scene, path, out: Path, frames: tuple[int, ...] | None = None) -> list[dict]:
    """ID buffers of a few frames as PNG (false colour) and what they show:
    share of pixels with geometry, nearest depth (m). Default: five frames
    evenly spread over the path."""
    from PIL import Image

    from skypoint.db.acquire import Acquirer

    if frames is None:
        frames = tuple(int(k) for k in np.unique(np.linspace(0, path.n_frames - 1, 5).astype(int)))

    out.mkdir(parents=True, exist_ok=True)
    acq = Acquirer(scene, path)
    rows = []
    try:
        for k in frames:
            ids = acq.render_ids(k, cover=False)
            z_ndc = 2.0 * acq.depth().astype(np.float64) - 1.0
            n, f = path.near, path.far
            depth = 2 * n * f / (f + n - z_ndc * (f - n))
            rgb = np.stack([(ids * 97) % 251, (ids * 57) % 241, (ids * 31) % 239], axis=-1).astype(np.uint8)
            rgb[ids == 0] = (135, 180, 230)
            Image.fromarray(rgb).save(out / f"ids_{k:03d}.png")
            rows.append({"frame": k, "geometry": float((ids > 0).mean()),
                         "nearest_m": float(depth[ids > 0].min()) if (ids > 0).any() else None})
    finally:
        acq.release()
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="path JSON to write")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--resolution", type=int, nargs=2, default=(1280, 720))
    ap.add_argument("--check", type=Path, help="write ID buffers of a few frames here")
    ap.add_argument("--scene", type=Path, action="append", help="building mesh file (repeatable; default Den Haag)")
    ap.add_argument("--terrain", type=Path, action="append", default=[],
                    help="terrain mesh file (repeatable; default: Den Haag's with Den Haag, else flat ground)")
    args = ap.parse_args()
    if args.scene:
        scene, path, _, terrain = city_workload(args.scene, args.terrain, args.frames, tuple(args.resolution))
        if isinstance(terrain, FlatGround):
            ground = args.out.with_name(args.out.stem + "_ground.obj")
            terrain.write_obj(ground)
            print(f"{ground}: flat ground at z = {terrain.vertices[0, 2]:.2f} m; add it to the scene")
            from skypoint.scene import load_scene

            scene = load_scene(list(args.scene) + [ground])
    else:
        scene, path, _ = denhaag_workload(args.frames, tuple(args.resolution))
    args.out.write_text(json.dumps(path.to_json(), indent=1))
    length = float(np.linalg.norm(np.diff(path.eyes, axis=0), axis=1).sum())
    print(f"{args.out}: {path.n_frames} frames, {length:.0f} m of street")
    if args.check:
        for row in check_frames(scene, path, args.check):
            print(row)


if __name__ == "__main__":
    sys.exit(main())
