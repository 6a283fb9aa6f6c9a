"""Receiver regions for adaptive shadow maps (paper §3.2, Fig. 4), pure numpy.

"grid": database points split recursively at the median of their longest
plan axis until a region holds at most `max_points` and is at most
`max_size` across (or is sparse: under `min_points`),
so each region's shadow maps cover only its own receivers.
"view": points sorted by distance from a viewer's eye and cut into
`n_regions` bands from near to far (the paper used 2), for one still view.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults


def grid_regions(points: np.ndarray, max_points: int = defaults.SHADOW.region_max_points,
                 min_size: float = defaults.SHADOW.region_min_size_m,
                 max_size: float = defaults.SHADOW.region_max_size_m,
                 min_points: int = defaults.SHADOW.region_min_points) -> list[np.ndarray]:
    """Index arrays (into points (N, 3)) of the regions, each spatially compact:
    split while over max_points (down to min_size across), or while wider than
    max_size and holding at least min_points."""
    out: list[np.ndarray] = []
    stack = [np.arange(len(points))]
    while stack:
        idx = stack.pop()
        p = points[idx, :2]
        extent = p.max(axis=0) - p.min(axis=0) if len(idx) else np.zeros(2)
        too_many = len(idx) > max_points and extent.max() > min_size
        too_wide = extent.max() > max_size and len(idx) >= min_points
        if not (too_many or too_wide):
            if len(idx):
                out.append(idx)
            continue
        axis = int(np.argmax(extent))
        order = np.argsort(p[:, axis], kind="stable")
        half = len(idx) // 2
        stack += [idx[order[:half]], idx[order[half:]]]
    return out


def view_regions(points: np.ndarray, viewer: np.ndarray, n_regions: int = 2) -> list[np.ndarray]:
    """Index arrays of n_regions bands of equal point count from near to far from viewer (3,)."""
    dist = np.linalg.norm(points - np.asarray(viewer, np.float64), axis=1)
    order = np.argsort(dist, kind="stable")
    return [part for part in np.array_split(order, max(1, int(n_regions))) if len(part)]


def make_regions(points: np.ndarray, regions: str = "grid", viewer=None, n_regions: int = 2,
                 max_points: int = defaults.SHADOW.region_max_points,
                 min_size: float = defaults.SHADOW.region_min_size_m,
                 max_size: float = defaults.SHADOW.region_max_size_m,
                 min_points: int = defaults.SHADOW.region_min_points) -> list[np.ndarray]:
    """Regions by strategy name ("grid" or "view"; "view" needs the viewer's eye)."""
    if regions == "grid":
        return grid_regions(points, max_points, min_size, max_size, min_points)
    if regions == "view":
        if viewer is None:
            raise ValueError("regions='view' needs viewer=eye position")
        return view_regions(points, viewer, n_regions)
    raise ValueError(f"unknown region strategy {regions!r}; valid: grid, view")
