"""The scene (triangles with albedo and labels) and its readers (OBJ, PLY, glTF).

    from skypoint.scene import Scene, load_scene, make_scene
"""
from skypoint.scene.core import (Scene, clean_scene, combine_scenes, common_crs, make_scene, pick_origin,
                                 split_groups, with_origin)
from skypoint.scene.load import READERS, known_extensions, load_scene, register_reader

__all__ = ["READERS", "Scene", "clean_scene", "combine_scenes", "common_crs", "known_extensions", "load_scene",
           "split_groups",
           "make_scene", "pick_origin", "register_reader", "with_origin"]
