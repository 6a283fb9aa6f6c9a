"""What a street path sees, by rays from its eyes (the street tests and
bench/city_path.py): the measure of "a path that stays in the streets"."""
from __future__ import annotations

import numpy as np

from skypoint.camera.street import plan_raycaster, tin_height

#: Street canyon: walls within this many metres left and right of the view.
CANYON_REACH_M = 25.0


def cast(scene, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(N,) hit distance (m) of each ray from origins (N, 3) along unit directions (N, 3); inf where none."""
    import open3d as o3d

    rays = np.concatenate([origins, directions], axis=1).astype(np.float32)
    return plan_raycaster(scene).cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)


def street_figures(buildings, street) -> dict:
    """Per frame of a StreetPath: the nearest wall "left" and "right" of the
    view (level rays at 90 +- 20 degrees off it), the "forward" hit distance,
    the "angle" (degrees) between the view and the path's tangent, whether the
    frame is in a "canyon" (walls within CANYON_REACH_M on both sides) and the
    eye's "height" over the ground TIN (None without one)."""
    p = street.path
    eyes = p.eyes
    view = p.targets - eyes
    view[:, 2] = 0.0
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    side = {}
    for name, sign in (("left", 1.0), ("right", -1.0)):
        best = np.full(len(eyes), np.inf)
        for off in np.radians([-20.0, -10.0, 0.0, 10.0, 20.0]):
            a = sign * (np.pi / 2 + off)
            c, s = np.cos(a), np.sin(a)
            d = np.column_stack([c * view[:, 0] - s * view[:, 1], s * view[:, 0] + c * view[:, 1], np.zeros(len(eyes))])
            best = np.minimum(best, cast(buildings, eyes, d))
        side[name] = best
    forward = cast(buildings, eyes, view)
    tangent = np.gradient(eyes[:, :2], axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    angle = np.degrees(np.arccos(np.clip((tangent * view[:, :2]).sum(axis=1), -1.0, 1.0)))
    canyon = (side["left"] <= CANYON_REACH_M) & (side["right"] <= CANYON_REACH_M)
    height = eyes[:, 2] - tin_height(street.ground, eyes[:, :2]) if street.ground is not None else None
    return {"canyon": canyon, "left": side["left"], "right": side["right"], "forward": forward,
            "angle": angle, "height": height}
