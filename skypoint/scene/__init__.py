"""The scene (triangles with albedo and labels) and its readers (OBJ, PLY, glTF).

    from skypoint.scene import Scene, load_scene, make_scene
"""
from skypoint.scene.core import Scene, clean_scene, combine_scenes, make_scene
from skypoint.scene.load import READERS, known_extensions, load_scene, register_reader

__all__ = ["READERS", "Scene", "clean_scene", "combine_scenes", "known_extensions", "load_scene", "make_scene",
           "register_reader"]
