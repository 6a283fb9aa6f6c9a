"""The camera: a path of frames (CameraPath, load_path), the one View, and the
street path generator (skypoint.camera.street)."""
from skypoint.camera.path import CameraPath, load_path, make_path, path_from_dict
from skypoint.camera.view import View

__all__ = ["CameraPath", "View", "load_path", "make_path", "path_from_dict"]
