"""The scene: triangles with albedo and labels (read by skypoint.scene.load).

Scene is plain numpy data (no GL). Several files combine into one scene (a city
plus its terrain).

World coordinates: Scene.vertices are local, relative to Scene.origin (float64
world coordinates of the local (0, 0, 0)), so everything float32 downstream
(the GL passes, the CPU rasteriser, the database's positions) stays exact for a
model published in RD New, UTM or Gauss-Krueger metres. A model near (0, 0, 0)
keeps origin zero and its vertices bit for bit (pick_origin).
"""
from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.validate import MAX_COORDINATE_M


@dataclass(frozen=True)
class Scene:
    """A triangle soup with per-triangle material data.

    vertices: (V, 3) float64 metres, z up, local: world = vertices + origin.
    triangles: (T, 3) int64 indices into vertices, counter-clockwise seen from
        the front, so (v1 - v0) x (v2 - v0) is the front normal.
    albedo: (T, 3) float32 linear RGB reflectance of each triangle.
    material: (T,) int32 index into material_names.
    group: (T,) int32 index into group_names (OBJ `g`/`o`, or the file name).
    sources: the files it was read from.
    origin: float64 world coordinates of the local (0, 0, 0) (zero for a model
        near the origin).
    crs: the world coordinates' CRS, a normalised id ("EPSG:<code>", or WKT
        where there is no code); None when the file does not say (OBJ, PLY, glTF).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    albedo: np.ndarray
    material: np.ndarray
    group: np.ndarray
    material_names: tuple[str, ...]
    group_names: tuple[str, ...]
    sources: tuple[str, ...] = ()
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)   # float64 world coordinates of the local (0,0,0)
    crs: str | None = None                                  # a normalised CRS id, "EPSG:<code>" (or WKT if no code)

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def corners(self) -> np.ndarray:
        """(T, 3, 3) float64 corner positions of every triangle."""
        return self.vertices[self.triangles]

    @property
    def face_normals(self) -> np.ndarray:
        """(T, 3) float64 unit front normals."""
        c = self.corners
        n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @property
    def areas(self) -> np.ndarray:
        """(T,) float64 triangle areas in m^2."""
        c = self.corners
        return 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64 [min, max] corner of the used vertices."""
        used = self.vertices[np.unique(self.triangles)]
        return np.stack([used.min(axis=0), used.max(axis=0)])

    @property
    def world_bounds(self) -> np.ndarray:
        """(2, 3) float64 bounds in world coordinates (bounds + origin)."""
        return self.bounds + np.asarray(self.origin, np.float64)

    def fingerprint(self) -> str:
        """A stable hash of the geometry and albedo: a database remembers the
        scene it was made from and refuses another."""
        h = hashlib.sha256()
        for a in (self.vertices.astype(np.float64), self.triangles.astype(np.int64), self.albedo.astype(np.float32)):
            h.update(np.ascontiguousarray(a).tobytes())
        if any(self.origin):    # a scene near the origin keeps the fingerprint it always had
            h.update(np.asarray(self.origin, np.float64).tobytes())
        return h.hexdigest()[:32]


def clean_scene(scene: Scene, path: Path) -> Scene:
    """Reject NaN/inf vertices, vertices past MAX_COORDINATE_M and empty scenes;
    drop degenerate triangles. Far-from-origin models are fine: load_scene
    gives them an origin (pick_origin)."""
    if scene.n_triangles == 0:
        raise InputError("the scene has no triangles", path)
    if not np.all(np.isfinite(scene.vertices)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(scene.vertices), axis=1)))
        raise InputError(f"{bad} vertices are NaN or infinite", path)
    reach = float(np.abs(scene.vertices + np.asarray(scene.origin, np.float64)).max())
    if reach > MAX_COORDINATE_M:
        raise InputError(f"vertices lie up to {reach:.3g} m from the origin, past {MAX_COORDINATE_M:.0e} m (farther "
                         "than any projected CRS reaches); is the model in another unit? Scale it to metres", path)
    t = scene.triangles
    repeated = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    keep = ~repeated & (scene.areas > defaults.SCENE.degenerate_area_m2)
    dropped = int(np.count_nonzero(~keep))
    if dropped:
        warnings.warn(f"{path}: dropped {dropped} degenerate triangles (zero area or repeated vertices)", stacklevel=2)
        if dropped == scene.n_triangles:
            raise InputError("every triangle is degenerate (zero area)", path)
        scene = replace(scene, triangles=t[keep], albedo=scene.albedo[keep], material=scene.material[keep],
                        group=scene.group[keep])
    return scene


def split_groups(scene: Scene, names: Sequence[str]) -> tuple[Scene | None, Scene | None]:
    """(the triangles whose group is not in `names`, those whose group is), each
    None when empty: e.g. a city file's buildings and its terrain ("terrain")."""
    chosen = np.isin(scene.group, [i for i, g in enumerate(scene.group_names) if g in set(names)])

    def part(mask: np.ndarray) -> Scene | None:
        if not mask.any():
            return None
        return replace(scene, triangles=scene.triangles[mask], albedo=scene.albedo[mask],
                       material=scene.material[mask], group=scene.group[mask])

    return part(~chosen), part(chosen)


def pick_origin(parts: Sequence[Scene]) -> tuple[float, float, float]:
    """The one origin of scenes read together: (0, 0, 0) when every used vertex
    lies within defaults.SCENE.far_from_origin_m of (0, 0, 0) (where float32
    positions step at most 1/128 m), so a model near the origin is unchanged
    bit for bit; else the bounding box's centre in whole metres in x and y,
    and z the whole metre at or below its lowest point (the cities' sidecars)."""
    lo = np.min([s.bounds[0] + np.asarray(s.origin, np.float64) for s in parts], axis=0)
    hi = np.max([s.bounds[1] + np.asarray(s.origin, np.float64) for s in parts], axis=0)
    if max(float(np.abs(lo).max()), float(np.abs(hi).max())) < defaults.SCENE.far_from_origin_m:
        return (0.0, 0.0, 0.0)
    centre = np.round((lo + hi) / 2)
    return (float(centre[0]), float(centre[1]), float(math.floor(lo[2])))


def with_origin(scene: Scene, origin: Sequence[float]) -> Scene:
    """The same scene with its vertices relative to `origin` (world coordinates unchanged)."""
    origin = tuple(float(x) for x in origin)
    if origin == tuple(scene.origin):
        return scene
    shift = np.asarray(scene.origin, np.float64) - np.asarray(origin, np.float64)
    return replace(scene, vertices=scene.vertices + shift, origin=origin)


def same_horizontal_crs(a: str, b: str) -> bool:
    """Whether two CRS ids share their horizontal CRS: RD New + NAP (EPSG:7415)
    and RD New (EPSG:28992) place x and y alike, so a model in one and its
    terrain in the other combine."""
    import pyproj

    def horizontal(crs: pyproj.CRS) -> pyproj.CRS:
        return crs.sub_crs_list[0] if crs.is_compound else crs

    try:
        return horizontal(pyproj.CRS.from_user_input(a)) == horizontal(pyproj.CRS.from_user_input(b))
    except pyproj.exceptions.CRSError:
        return False


def common_crs(parts: Sequence[Scene]) -> str | None:
    """The CRS scenes share (None where no file says; the first file's where
    they differ only in height, same_horizontal_crs). InputError naming both
    files and both CRSs when two files give different horizontal ones."""
    first: Scene | None = None
    for s in parts:
        if s.crs is None:
            continue
        if first is None:
            first = s
        elif s.crs != first.crs and not same_horizontal_crs(s.crs, first.crs):
            a = first.sources[0] if first.sources else "<memory>"
            b = s.sources[0] if s.sources else "<memory>"
            raise InputError(f"in {first.crs}, but {b} is in {s.crs}: the scene files must share one CRS "
                             "(reproject one of them)", a)
    return None if first is None else first.crs


def combine_scenes(parts: Sequence[Scene]) -> Scene:
    """Concatenate scenes, offsetting indices and merging label names; the
    result keeps the first part's origin (the others are moved to it) and the
    CRS they share (InputError naming both files for two different ones)."""
    crs = common_crs(parts)
    if len(parts) == 1:
        return parts[0]
    origin = parts[0].origin
    parts = [with_origin(s, origin) for s in parts]
    verts, tris, alb, mats, grps = [], [], [], [], []
    mat_names: list[str] = []
    grp_names: list[str] = []
    offset = 0
    for s in parts:
        verts.append(s.vertices)
        tris.append(s.triangles + offset)
        offset += s.vertices.shape[0]
        alb.append(s.albedo)
        mats.append(_remap(s.material, s.material_names, mat_names))
        grps.append(_remap(s.group, s.group_names, grp_names))
    return Scene(np.concatenate(verts), np.concatenate(tris), np.concatenate(alb), np.concatenate(mats),
                 np.concatenate(grps), tuple(mat_names), tuple(grp_names),
                 tuple(src for s in parts for src in s.sources), origin, crs)


def _remap(index: np.ndarray, names: Sequence[str], merged: list[str]) -> np.ndarray:
    lut = np.empty(len(names), dtype=np.int32)
    for i, name in enumerate(names):
        if name not in merged:
            merged.append(name)
        lut[i] = merged.index(name)
    return lut[index] if len(names) else index.astype(np.int32)


def make_scene(vertices: np.ndarray, triangles: np.ndarray, albedo: np.ndarray | None = None,
               material: np.ndarray | None = None, material_names: Sequence[str] = ("default",),
               source: str = "<memory>") -> Scene:
    """Build a Scene from arrays (tests, samples); albedo defaults to grey."""
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    t = triangles.shape[0]
    if albedo is None:
        albedo = np.tile(np.asarray(defaults.SCENE.albedo, np.float32), (t, 1))
    albedo = np.broadcast_to(np.asarray(albedo, np.float32), (t, 3)).copy()
    if material is None:
        material = np.zeros(t, np.int32)
    return Scene(np.asarray(vertices, np.float64).reshape(-1, 3), triangles, albedo,
                 np.asarray(material, np.int32), np.zeros(t, np.int32), tuple(material_names), (Path(source).stem,),
                 (source,))
