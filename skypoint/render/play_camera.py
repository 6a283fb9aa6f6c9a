"""State of `play` without any window: where on the path we are, whether the
viewer flies freely, speed and exposure (no GL, no pyglet; tested alone)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skypoint import defaults
from skypoint.camera.path import CameraPath
from skypoint.camera.view import View

#: Playback speeds [ and ] step through (x the path's fps).
SPEEDS = defaults.PLAY.speeds
#: Exposure change per - / = press (stops).
EXPOSURE_STEP = defaults.PLAY.exposure_step_stops
#: Free-flight speed (m/s) and mouse sensitivity (degrees per pixel dragged).
FLY_SPEED = defaults.PLAY.fly_speed_m_s
MOUSE_DEG_PER_PX = defaults.PLAY.mouse_deg_per_px


@dataclass
class PlayState:
    """Playback position (frame, a float between frames while playing),
    pause, speed index into SPEEDS, exposure stops and the free camera."""

    path: CameraPath
    frame: float = 0.0
    playing: bool = True
    speed_index: int = SPEEDS.index(1.0)
    stops: float = 0.0
    free: bool = False
    eye: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0     # degrees clockwise from north (+y)
    pitch: float = 0.0   # degrees above the horizon

    @property
    def k(self) -> int:
        """The path frame shown."""
        return int(self.frame) % self.path.n_frames

    @property
    def speed(self) -> float:
        return SPEEDS[self.speed_index]

    def advance(self, dt: float) -> None:
        """Move along the path by dt seconds of playback (looping)."""
        if self.playing and not self.free:
            self.frame = (self.frame + dt * self.path.fps * self.speed) % self.path.n_frames

    def toggle(self) -> None:
        self.playing = not self.playing

    def step(self, n: int) -> None:
        """One frame forward (n = 1) or back (-1); pauses and returns to the path."""
        self.playing, self.free = False, False
        self.frame = float((self.k + n) % self.path.n_frames)

    def faster(self, n: int) -> None:
        self.speed_index = int(np.clip(self.speed_index + n, 0, len(SPEEDS) - 1))

    def expose(self, n: int) -> None:
        self.stops += n * EXPOSURE_STEP

    def leave_path(self) -> None:
        """Start flying from the current path camera."""
        if self.free:
            return
        eye, target = self.path.eyes[self.k], self.path.targets[self.k]
        d = (target - eye) / np.linalg.norm(target - eye)
        self.eye = eye.astype(np.float64).copy()
        self.yaw = float(np.degrees(np.arctan2(d[0], d[1])))
        self.pitch = float(np.degrees(np.arcsin(np.clip(d[2], -1, 1))))
        self.free, self.playing = True, False

    def back_to_path(self) -> None:
        self.free = False

    def forward(self) -> np.ndarray:
        y, p = np.radians(self.yaw), np.radians(self.pitch)
        return np.array([np.sin(y) * np.cos(p), np.cos(y) * np.cos(p), np.sin(p)])

    def fly(self, forward: float, right: float, up: float, dt: float) -> None:
        """Move the free camera: forward/right/up in [-1, 1] for dt seconds."""
        self.leave_path()
        f = self.forward()
        r = np.array([np.cos(np.radians(self.yaw)), -np.sin(np.radians(self.yaw)), 0.0])
        self.eye = self.eye + FLY_SPEED * dt * (forward * f + right * r + up * np.array([0.0, 0.0, 1.0]))

    def look(self, dx_px: float, dy_px: float) -> None:
        """Turn by a mouse drag of (dx, dy) pixels (right, up positive)."""
        self.leave_path()
        self.yaw = (self.yaw + dx_px * MOUSE_DEG_PER_PX) % 360.0
        self.pitch = float(np.clip(self.pitch + dy_px * MOUSE_DEG_PER_PX, -89.0, 89.0))

    def view(self) -> View:
        """The camera to draw now."""
        if not self.free:
            return View.from_path(self.path, self.k)
        p = self.path
        return View(self.eye.copy(), self.eye + self.forward(), p.fov_y, p.near, p.far, tuple(p.resolution))
