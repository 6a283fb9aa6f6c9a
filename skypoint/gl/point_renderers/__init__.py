"""The point renderers (paper §4.3, playback): one PointRenderer subclass per
method draws a PointCloud from a View, with the sky behind it, into
offscreen targets or a window. Methods, registered by name in METHODS:
"compute" (compute-shader rasteriser: compute), "cpu" (the same keys and
frames from compiled loops: cpu) and "points" (plain GL_POINTS, where
compute shaders are missing: gl_points); "auto" picks one per context
(resolve_method). Far chunks draw an LOD prefix of their points
(points.view.lod_chunks). See docs/playback.md.
"""
from __future__ import annotations

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.gl.point_renderers.base import Frame, PointRenderer
from skypoint.gl.point_renderers.compute import ComputePointRenderer
from skypoint.gl.point_renderers.cpu import CpuPointRenderer
from skypoint.gl.point_renderers.gl_points import GLPointsRenderer
from skypoint.points.cloud import PointCloud

__all__ = ["METHODS", "ComputePointRenderer", "CpuPointRenderer", "Frame", "GLPointsRenderer", "PointRenderer",
           "make_point_renderer", "resolve_method"]

#: The renderer class of each point method, by name ("auto": resolve_method).
METHODS: dict[str, type[PointRenderer]] = {
    cls.method: cls for cls in (ComputePointRenderer, CpuPointRenderer, GLPointsRenderer)}


def resolve_method(ctx, method: str) -> str:
    """The point method `method` names on context ctx: "auto" is "cpu" on
    software GL (there the compiled loops beat a compute shader on the same
    cores: docs/playback.md#cpu-rasteriser) and "compute" on a GPU; the others
    are themselves. Raises InputError for a name not in METHODS."""
    if method == "auto":
        from skypoint.gl.context import is_software

        return "cpu" if is_software(ctx) else "compute"
    if method not in METHODS:
        raise InputError(f"unknown point method '{method}'; valid: {', '.join(defaults.POINTS.methods)}")
    return method


def make_point_renderer(ctx, cloud: PointCloud, resolution: tuple[int, int], sky_table: np.ndarray,
                        method: str = "auto") -> PointRenderer:
    """The renderer of `method` ("auto", "compute", "cpu" or "points";
    resolve_method) for `cloud` at resolution (w, h) on moderngl context ctx,
    with the lat-long sky map sky_table (points.sky.sky_map) behind it."""
    return METHODS[resolve_method(ctx, method)](ctx, cloud, resolution, sky_table)
