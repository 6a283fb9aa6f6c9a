"""The preprocess stages that write a point database: acquisition along the
camera path (GL ID buffer), the nearest approach of every point to the path,
colouring with the light engine, and the points export.

    from skypoint.preprocess import preprocess, relight
"""
from skypoint.preprocess.pipeline import PreprocessReport, preprocess
from skypoint.preprocess.relight import RelightReport, relight
from skypoint.preprocess.visibility import VisibilityReport, compute_visibility

__all__ = ["PreprocessReport", "RelightReport", "VisibilityReport", "compute_visibility", "preprocess", "relight"]
