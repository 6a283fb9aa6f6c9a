"""The preprocess stages that write a point database: acquisition along the
camera path (GL ID buffer), the nearest approach of every point to the path,
colouring with the light engine, and the points export.

    from skypoint.preprocess import preprocess
"""
from skypoint.preprocess.pipeline import PreprocessReport, preprocess

__all__ = ["PreprocessReport", "preprocess"]
