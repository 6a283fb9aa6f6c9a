"""The room a point renderer keeps for points that come and go (streaming
playback, skypoint.points.stream): a fixed number of point slots, filled
and emptied a chunk at a time, so the renderer's buffers are allocated once
and never hold more than the memory budget allows. No GL here.
"""
from __future__ import annotations

from dataclasses import dataclass

from skypoint import defaults


@dataclass(frozen=True)
class PointPool:
    """What a renderer needs to know to draw resident chunks instead of a
    whole PointCloud: capacity, the point slots of its buffers;
    has_normal, whether the points have surfels (else facing squares);
    max_splat_px, as PointCloud.max_splat_px."""

    capacity: int
    has_normal: bool = True
    max_splat_px: int = defaults.POINTS.max_splat_px

    @property
    def n_points(self) -> int:
        return int(self.capacity)
