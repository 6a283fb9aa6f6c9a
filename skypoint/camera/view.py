"""The camera: one view (eye, target, field of view, clip distances,
resolution) and its maths (basis, view and projection matrices, ray basis).
A path's frame (CameraPath.camera(k)) and `play`'s free camera are both a View.
Up is +z; the matrices follow OpenGL (the camera looks down -z, depth -1..1).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from skypoint.camera.path import CameraPath


def camera_basis(eye: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(right, up, forward) for a camera with +z up; looking straight up or down uses +y as up."""
    fwd = np.asarray(target, np.float64) - np.asarray(eye, np.float64)
    fwd = fwd / np.linalg.norm(fwd)
    world_up = np.array([0.0, 0.0, 1.0]) if abs(fwd[2]) < 0.999 else np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, world_up)
    right /= np.linalg.norm(right)
    return right, np.cross(right, fwd), fwd


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) world -> camera matrix."""
    r, u, f = camera_basis(eye, target)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ np.asarray(eye, np.float64)
    return m


def perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) OpenGL perspective projection."""
    f = 1.0 / np.tan(np.radians(fov_y) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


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

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors."""
        return camera_basis(self.eye, self.target)

    def view_matrix(self) -> np.ndarray:
        """(4, 4) float64 world -> camera (OpenGL: camera looks down -z)."""
        return look_at(self.eye, self.target)

    def projection_matrix(self) -> np.ndarray:
        """(4, 4) float64 camera -> clip, OpenGL convention (depth -1..1)."""
        return perspective(self.fov_y, self.aspect, self.near, self.far)

    def view_projection(self) -> np.ndarray:
        """(4, 4) float64 world -> clip (OpenGL); read-only (computed once: a
        frame asks for it several times, and numpy's small-array calls add
        up to a millisecond a frame)."""
        return self._view_projection

    @cached_property
    def _view_projection(self) -> np.ndarray:
        vp = self.projection_matrix() @ self.view_matrix()
        vp.flags.writeable = False
        return vp

    def focal_px(self) -> float:
        """Pixels per unit of tan(angle) vertically: h / (2 tan(fov_y / 2))."""
        return self.resolution[1] / (2.0 * np.tan(np.radians(self.fov_y) / 2.0))

    def ray_basis(self) -> np.ndarray:
        """(3, 3) float64 rows right*tan*aspect, up*tan, forward: the direction
        through NDC (x, y) is x*row0 + y*row1 + row2 (CameraPath.pixel_directions);
        read-only, computed once."""
        return self._ray_basis

    @cached_property
    def _ray_basis(self) -> np.ndarray:
        r, u, f = camera_basis(self.eye, self.target)
        t = np.tan(np.radians(self.fov_y) / 2.0)
        basis = np.stack([r * t * self.aspect, u * t, f])
        basis.flags.writeable = False
        return basis
