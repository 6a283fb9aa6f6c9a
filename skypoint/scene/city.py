"""What the city readers (cityjson.py, citygml.py) share: opening a file that
may be gzip-compressed, semantic classes and their default albedo, polygons
(with holes) triangulated in their own plane, and the Scene built from them.
"""
from __future__ import annotations

import gzip
import io
import warnings
import zlib
from collections import Counter
from pathlib import Path

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.scene.core import Scene
from skypoint.scene.crs import geographic_to_utm, is_geographic

#: Default albedo (linear RGB) per semantic class: nominal values, like the OBJ
#: conversions' Kd; a materials TOML (--materials) overrides them.
CLASS_ALBEDO: dict[str, tuple[float, float, float]] = {
    "roof": (0.30, 0.20, 0.16),          # tiles and bitumen
    "wall": (0.60, 0.57, 0.52),          # light brick and render
    "ground": (0.30, 0.30, 0.30),        # a building's bottom face
    "terrain": (0.22, 0.25, 0.18),       # mixed paving and vegetation
    "window": (0.10, 0.11, 0.12),        # glazing seen from outside
    "door": (0.35, 0.28, 0.22),          # wood and painted doors
    "installation": (0.45, 0.45, 0.45),  # balconies, dormers, chimneys
    "other": (0.40, 0.45, 0.50),         # closure, ceiling and unlabelled surfaces
}
#: Semantic types (CityJSON surfaces[].type, CityGML element names) -> class.
SEMANTIC_CLASS = {
    "RoofSurface": "roof", "WallSurface": "wall", "GroundSurface": "ground", "Window": "window", "Door": "door",
    "BuildingInstallation": "installation", "IntBuildingInstallation": "installation",
    "BridgeInstallation": "installation", "TunnelInstallation": "installation",
    "OuterBuildingInstallation": "installation", "TINRelief": "terrain", "ClosureSurface": "closure",
    "OuterCeilingSurface": "outerceiling", "OuterFloorSurface": "outerfloor", "CeilingSurface": "ceiling",
    "FloorSurface": "floor", "InteriorWallSurface": "interiorwall", "WaterSurface": "water",
    "WaterGroundSurface": "waterground", "TrafficArea": "traffic", "AuxiliaryTrafficArea": "traffic",
}
#: A polygon whose corners lie further than this (m) from its plane counts as
#: non-planar (it is still triangulated in the plane of its Newell normal).
PLANAR_TOLERANCE_M = 0.01
#: Triangles (relative to the polygon's area) missing or extra after earcut
#: mark a self-intersecting polygon (earcut's triangles are kept).
AREA_MISMATCH = 1e-3


def class_of(semantic_type: str | None) -> str:
    """A semantic type to its lower-case class ("other" for none)."""
    if not semantic_type:
        return "other"
    if semantic_type in SEMANTIC_CLASS:
        return SEMANTIC_CLASS[semantic_type]
    name = semantic_type.split(":")[-1]   # "+ExtensionSurface", "bldg:X"
    name = name.lstrip("+")
    return SEMANTIC_CLASS.get(name, name[:-7].lower() if name.endswith("Surface") and len(name) > 7 else name.lower())


def read_bytes_stream(path: Path):
    """A binary file object of `path`, decompressed when it is gzip (by its
    magic bytes, whatever the name)."""
    with open(path, "rb") as f:
        magic = f.read(2)
    return gzip.open(path, "rb") if magic == b"\x1f\x8b" else open(path, "rb")


#: What a truncated or corrupt gzip stream raises while being read.
GZIP_ERRORS = (EOFError, gzip.BadGzipFile, zlib.error)


def gzip_error(path: Path, exc: Exception) -> InputError:
    what = "truncated" if isinstance(exc, EOFError) else "corrupt"
    return InputError(f"the gzip stream is {what} ({exc}); download the file again", path)


def text_stream(path: Path):
    return io.TextIOWrapper(read_bytes_stream(path), encoding="utf-8")


def _newell(ring: np.ndarray) -> np.ndarray:
    nxt = np.roll(ring, -1, axis=0)
    return np.array([np.sum((ring[:, 1] - nxt[:, 1]) * (ring[:, 2] + nxt[:, 2])),
                     np.sum((ring[:, 2] - nxt[:, 2]) * (ring[:, 0] + nxt[:, 0])),
                     np.sum((ring[:, 0] - nxt[:, 0]) * (ring[:, 1] + nxt[:, 1]))])


def _area2d(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) unit normals -> unit u, v with u x v = normal."""
    axis = np.eye(3)[np.argmin(np.abs(normal), axis=1)]
    u = np.cross(axis, normal)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(normal, u)


def _clean_ring(ring: np.ndarray, index: np.ndarray | None):
    """Drop the closing repeat and consecutive repeats of a ring."""
    keep = np.ones(len(ring), bool)
    if len(ring) > 1:
        keep[1:] = np.any(ring[1:] != ring[:-1], axis=1)
        if np.all(ring[-1] == ring[0]):
            keep[-1] = False
    return ring[keep], (None if index is None else index[keep])


class Builder:
    """Polygons (rings of world coordinates, or of indices into a shared vertex
    array) with a class each -> a Scene; counts what it repaired and dropped."""

    def __init__(self, shared: bool = False):
        self.shared = shared
        self.chunks: list[np.ndarray] = []
        self.n_own = 0
        self.tris: list[np.ndarray] = []
        self.classes: list[str] = []
        self.tri_class: list[int] = []
        self.counts: Counter = Counter()
        self.pending: dict[int, list] = {}

    def class_index(self, cls: str) -> int:
        if cls not in self.classes:
            self.classes.append(cls)
        return self.classes.index(cls)

    def add_polygon(self, rings: list[np.ndarray], cls: str, indices: list[np.ndarray] | None = None,
                    flip: bool = False) -> None:
        """rings: (n, 3) float64 each, the outer first; indices: the rings'
        indices into the shared vertex array (CityJSON), else the coordinates
        are this polygon's own vertices. flip reverses the orientation.
        Hole-free polygons are kept for one vectorised pass (triangulate())."""
        self.counts["polygons"] += 1
        cleaned, cleaned_idx = [], []
        for k, ring in enumerate(rings):
            r, i = _clean_ring(np.asarray(ring, np.float64), None if indices is None else indices[k])
            if len(r) < 3:
                if k == 0:
                    self.counts["degenerate"] += 1
                    return
                self.counts["holes dropped"] += 1
                continue
            cleaned.append(r)
            cleaned_idx.append(i)
        c = self.class_index(cls)
        if len(cleaned) == 1:
            self.pending.setdefault(len(cleaned[0]), []).append((cleaned[0], cleaned_idx[0], c, flip))
        else:
            self._with_holes(cleaned, cleaned_idx, c, flip)

    def _emit(self, tri: np.ndarray, pts: np.ndarray, idx: np.ndarray | None, c: int) -> None:
        if idx is None:
            tri = tri + self.n_own
            self.chunks.append(pts)
            self.n_own += len(pts)
        else:
            tri = idx[tri]
        self.tris.append(tri)
        self.tri_class.append(np.full(len(tri), c, np.int32))

    def _with_holes(self, cleaned, cleaned_idx, c: int, flip: bool) -> None:
        import mapbox_earcut

        pts = np.concatenate(cleaned)
        local = pts - pts[0]
        normal = _newell(local[: len(cleaned[0])])
        length = float(np.linalg.norm(normal))
        if not length > 2 * defaults.SCENE.degenerate_area_m2:
            self.counts["degenerate"] += 1
            return
        normal /= length
        if np.max(np.abs((local - local.mean(axis=0)) @ normal)) > PLANAR_TOLERANCE_M:
            self.counts["non-planar"] += 1
        u, v = _basis(normal[None])
        flat = np.column_stack([local @ u[0], local @ v[0]])
        ends = np.cumsum([len(r) for r in cleaned]).astype(np.uint32)
        tri = np.asarray(mapbox_earcut.triangulate_float64(flat, ends), np.int64).reshape(-1, 3)
        if len(tri) == 0:
            self.counts["degenerate"] += 1
            return
        a, b, cc = flat[tri[:, 0]], flat[tri[:, 1]], flat[tri[:, 2]]
        signed = 0.5 * ((b[:, 0] - a[:, 0]) * (cc[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (cc[:, 0] - a[:, 0]))
        tri = np.where((signed < 0)[:, None], tri[:, [0, 2, 1]], tri)
        expected = abs(_area2d(flat[: len(cleaned[0])]))
        start = len(cleaned[0])
        for r in cleaned[1:]:
            expected -= abs(_area2d(flat[start:start + len(r)]))
            start += len(r)
        if abs(float(np.abs(signed).sum()) - expected) > AREA_MISMATCH * max(expected, 1e-12):
            self.counts["self-intersecting"] += 1
        if flip:
            tri = tri[:, [0, 2, 1]]
        self._emit(tri, pts, None if cleaned_idx[0] is None else np.concatenate(cleaned_idx), c)

    def triangulate(self) -> None:
        """Triangulate the pending hole-free polygons, those of one corner count together."""
        import mapbox_earcut

        for n, group in sorted(self.pending.items()):
            P = np.stack([g[0] for g in group])                      # (k, n, 3)
            local = P - P[:, :1]
            nxt = np.roll(local, -1, axis=1)
            normal = np.stack([np.sum((local[..., 1] - nxt[..., 1]) * (local[..., 2] + nxt[..., 2]), axis=1),
                               np.sum((local[..., 2] - nxt[..., 2]) * (local[..., 0] + nxt[..., 0]), axis=1),
                               np.sum((local[..., 0] - nxt[..., 0]) * (local[..., 1] + nxt[..., 1]), axis=1)], axis=1)
            length = np.linalg.norm(normal, axis=1)
            ok = length > 2 * defaults.SCENE.degenerate_area_m2
            self.counts["degenerate"] += int(np.count_nonzero(~ok))
            normal = np.where(ok[:, None], normal / np.where(ok, length, 1.0)[:, None], [0.0, 0.0, 1.0])
            off = np.einsum("knj,kj->kn", local - local.mean(axis=1, keepdims=True), normal)
            self.counts["non-planar"] += int(np.count_nonzero(ok & (np.abs(off).max(axis=1) > PLANAR_TOLERANCE_M)))
            u, v = _basis(normal)
            flat = np.stack([np.einsum("knj,kj->kn", local, u), np.einsum("knj,kj->kn", local, v)], axis=2)
            expected = 0.5 * np.abs(np.sum(flat[..., 0] * np.roll(flat[..., 1], -1, axis=1)
                                           - np.roll(flat[..., 0], -1, axis=1) * flat[..., 1], axis=1))
            tris, owner = [], []
            end = np.array([n], np.uint32)
            for k in np.flatnonzero(ok):
                if n == 3:
                    t = np.array([[0, 1, 2]], np.int64)
                else:
                    t = np.asarray(mapbox_earcut.triangulate_float64(flat[k], end), np.int64).reshape(-1, 3)
                    if len(t) == 0:
                        self.counts["degenerate"] += 1
                        continue
                tris.append(t)
                owner.append(np.full(len(t), k))
            if not tris:
                continue
            tri = np.concatenate(tris)
            own = np.concatenate(owner)
            f = flat[own[:, None], tri]                                # (T, 3, 2)
            signed = 0.5 * ((f[:, 1, 0] - f[:, 0, 0]) * (f[:, 2, 1] - f[:, 0, 1])
                            - (f[:, 1, 1] - f[:, 0, 1]) * (f[:, 2, 0] - f[:, 0, 0]))
            flips = np.array([g[3] for g in group])[own]
            tri = np.where(((signed < 0) != flips)[:, None], tri[:, [0, 2, 1]], tri)
            got = np.bincount(own, np.abs(signed), minlength=len(group))
            bad = ok & (np.abs(got - expected) > AREA_MISMATCH * np.maximum(expected, 1e-12))
            self.counts["self-intersecting"] += int(np.count_nonzero(bad))
            cls = np.array([g[2] for g in group], np.int32)
            if group[0][1] is None:
                base = self.n_own + n * np.arange(len(group))
                self.chunks.append(P.reshape(-1, 3))
                self.n_own += n * len(group)
                self.tris.append(tri + base[own][:, None])
            else:
                idx = np.stack([g[1] for g in group])
                self.tris.append(idx[own[:, None], tri])
            self.tri_class.append(cls[own])
        self.pending.clear()

    def repair_line(self) -> str:
        c = self.counts
        fixed = [f"{c[k]} {k}" for k in ("non-planar", "self-intersecting") if c[k]]
        dropped = [f"{c[k]} {k}" for k in ("degenerate", "holes dropped") if c[k]]
        return (f"{c['polygons']} polygons"
                + (f", triangulated as they are though {' and '.join(fixed)}" if fixed else "")
                + (f", dropped {', '.join(dropped)}" if dropped else ""))

    def scene(self, path: Path, vertices: np.ndarray | None = None, crs: str | None = None) -> Scene:
        """The Scene; `vertices` is the shared vertex array (indices given to add_polygon)."""
        self.triangulate()
        if not self.tris:
            raise InputError("the file has no surfaces to draw", path)
        verts = vertices if self.shared else np.concatenate(self.chunks)
        tris = np.concatenate(self.tris)
        group = np.concatenate(self.tri_class)
        names = tuple(self.classes)
        lut = np.array([CLASS_ALBEDO.get(n, defaults.SCENE.albedo) for n in names], np.float32)
        verts = np.asarray(verts, np.float64)
        if crs is not None and is_geographic(crs):
            verts, utm = geographic_to_utm(verts, crs)
            warnings.warn(f"{path}: the CRS {crs} is geographic (degrees); projected to UTM ({utm}) at the "
                          "model's centre", stacklevel=3)
            crs = utm
        return Scene(verts, tris, lut[group], group.copy(), group, names, names, (str(path),), crs=crs)
