"""One camera the point renderer draws from: a frame of the path, or the free
camera of `play`. Also the CPU frustum test of chunk bounds (no GL here)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint.camera_path import CameraPath, camera_basis, look_at, perspective


@dataclass(frozen=True)
class View:
    """eye, target: (3,) float64 metres; fov_y degrees (vertical); near/far m;
    resolution (w, h) px. Up is +z as everywhere in skypoint."""

    eye: np.ndarray
    target: np.ndarray
    fov_y: float
    near: float
    far: float
    resolution: tuple[int, int]

    @classmethod
    def from_path(cls, path: CameraPath, k: int) -> "View":
        return cls(np.asarray(path.eyes[k], np.float64), np.asarray(path.targets[k], np.float64),
                   path.fov_y, path.near, path.far, tuple(path.resolution))

    @property
    def aspect(self) -> float:
        return self.resolution[0] / self.resolution[1]

    def view_matrix(self) -> np.ndarray:
        """(4, 4) float64 world -> camera."""
        return look_at(self.eye, self.target)

    def view_projection(self) -> np.ndarray:
        """(4, 4) float64 world -> clip (OpenGL)."""
        return perspective(self.fov_y, self.aspect, self.near, self.far) @ self.view_matrix()

    def focal_px(self) -> float:
        """Pixels per unit of tan(angle) vertically: h / (2 tan(fov_y / 2))."""
        return self.resolution[1] / (2.0 * np.tan(np.radians(self.fov_y) / 2.0))

    def ray_basis(self) -> np.ndarray:
        """(3, 3) float64 rows right*tan*aspect, up*tan, forward: the direction
        through NDC (x, y) is x*row0 + y*row1 + row2 (CameraPath.pixel_directions)."""
        r, u, f = camera_basis(self.eye, self.target)
        t = np.tan(np.radians(self.fov_y) / 2.0)
        return np.stack([r * t * self.aspect, u * t, f])


def visible_chunks(bounds: np.ndarray, view_projection: np.ndarray) -> np.ndarray:
    """Indices (m,) int64 of chunks whose box (c, 2, 3) is not wholly outside
    one clip plane of view_projection (4, 4): conservative frustum culling."""
    if bounds.shape[0] == 0:
        return np.zeros(0, np.int64)
    corners = np.stack(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij"), -1).reshape(8, 3)
    pts = np.where(corners[None, :, :] == 0, bounds[:, None, 0, :], bounds[:, None, 1, :]).astype(np.float64)
    clip = np.concatenate([pts, np.ones(pts.shape[:2] + (1,))], axis=-1) @ view_projection.T  # (c, 8, 4)
    x, y, z, w = clip[..., 0], clip[..., 1], clip[..., 2], clip[..., 3]
    outside = np.zeros(bounds.shape[0], bool)
    for side in (x, -x, y, -y, z, -z):
        outside |= np.all(side > w, axis=1)
    return np.flatnonzero(~outside)
