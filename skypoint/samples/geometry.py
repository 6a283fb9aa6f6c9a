"""Vectorised builders of simple solids for the samples: boxes, gabled roofs, quads."""
from __future__ import annotations

import numpy as np

# Corners of the unit box [0,1]^3, and its faces as CCW-from-outside triangles
# (no bottom: it lies on the ground and is never seen).
_BOX_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                         [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], np.float64)
_BOX_TRIS = np.array([[4, 5, 6], [4, 6, 7],            # top
                      [0, 1, 5], [0, 5, 4],            # south (-y)
                      [1, 2, 6], [1, 6, 5],            # east (+x)
                      [2, 3, 7], [2, 7, 6],            # north (+y)
                      [3, 0, 4], [3, 4, 7]], np.int64)  # west (-x)
BOX_TRIANGLES = len(_BOX_TRIS)


def boxes(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned boxes from corners lo, hi (n, 3): (8n, 3) vertices, (10n, 3) triangles."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    n = lo.shape[0]
    verts = lo[:, None, :] + _BOX_CORNERS[None] * (hi - lo)[:, None, :]
    tris = _BOX_TRIS[None] + 8 * np.arange(n)[:, None, None]
    return verts.reshape(-1, 3), tris.reshape(-1, 3)


def gable_roofs(lo: np.ndarray, hi: np.ndarray, ridge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gabled roofs on top of boxes lo..hi, ridge along x, ridge height above the top (n,)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    n = lo.shape[0]
    x0, y0, x1, y1, z = lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1], hi[:, 2]
    ym, zr = (y0 + y1) / 2, z + ridge
    v = np.stack([np.stack([x0, y0, z], 1), np.stack([x1, y0, z], 1), np.stack([x1, y1, z], 1),
                  np.stack([x0, y1, z], 1), np.stack([x0, ym, zr], 1), np.stack([x1, ym, zr], 1)], 1)
    t = np.array([[0, 1, 5], [0, 5, 4],     # south slope
                  [2, 3, 4], [2, 4, 5],     # north slope
                  [1, 2, 5], [3, 0, 4]], np.int64)  # gable ends (east, west)
    return v.reshape(-1, 3), (t[None] + 6 * np.arange(n)[:, None, None]).reshape(-1, 3)


def quad(x0: float, y0: float, x1: float, y1: float, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """An upward-facing rectangle as 2 triangles."""
    v = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], np.float64)
    return v, np.array([[0, 1, 2], [0, 2, 3]], np.int64)


class MeshBuilder:
    """Collects parts with a material name each into one Scene."""

    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []
        self.tris: list[np.ndarray] = []
        self.mats: list[np.ndarray] = []
        self.names: list[str] = []
        self.albedos: list[tuple[float, float, float]] = []
        self._n = 0

    def material(self, name: str, albedo: tuple[float, float, float]) -> int:
        if name not in self.names:
            self.names.append(name)
            self.albedos.append(albedo)
        return self.names.index(name)

    def add(self, verts: np.ndarray, tris: np.ndarray, material: int | np.ndarray) -> None:
        self.verts.append(verts)
        self.tris.append(tris + self._n)
        self._n += len(verts)
        mat = np.broadcast_to(np.asarray(material, np.int32), (len(tris),)) if np.ndim(material) == 0 else np.asarray(material, np.int32)
        self.mats.append(mat)

    def build(self, source: str):
        from skypoint.scene import make_scene

        mats = np.concatenate(self.mats)
        albedo = np.asarray(self.albedos, np.float32)[mats]
        return make_scene(np.concatenate(self.verts), np.concatenate(self.tris), albedo, mats, self.names, source)
