"""PLY and glTF/GLB readers through open3d (imported only when such a file is read).

PLY: vertex colours (8-bit sRGB by convention) become the triangle's albedo.
glTF: each mesh keeps its material's base colour (already linear in glTF).
"""
from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import numpy as np

from skypoint import defaults
from skypoint.constants import SRGB_DECODE_LIMIT, SRGB_GAMMA, SRGB_LINEAR_SLOPE, SRGB_OFFSET
from skypoint.errors import InputError
from skypoint.scene.core import Scene


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding of sRGB values in [0, 1]."""
    c = np.asarray(c, np.float64)
    return np.where(c <= SRGB_DECODE_LIMIT, c / SRGB_LINEAR_SLOPE, ((c + SRGB_OFFSET) / (1 + SRGB_OFFSET)) ** SRGB_GAMMA)


@contextlib.contextmanager
def _native_output_silenced():
    """open3d's C++ library (and RPly in it) prints its warnings on stdout (with
    colour codes) and stderr; while it reads, its output goes nowhere and our
    own one-line errors speak."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)


def read_ply(path: Path) -> Scene:
    import open3d as o3d

    with _native_output_silenced():
        mesh = o3d.io.read_triangle_mesh(str(path))
    v = np.asarray(mesh.vertices, np.float64)
    t = np.asarray(mesh.triangles, np.int64)
    if t.size == 0:
        raise InputError("no triangles could be read (is it a mesh PLY?)", path)
    if t.min() < 0 or t.max() >= len(v):
        face = int(np.flatnonzero((t < 0).any(axis=1) | (t >= len(v)).any(axis=1))[0])
        bad = int(t[face][(t[face] < 0) | (t[face] >= len(v))][0])
        raise InputError(f"face {face} (counting from 0) has vertex index {bad}, past the {len(v)} vertices (0..{len(v) - 1})", path)
    if mesh.has_vertex_colors():
        albedo = srgb_to_linear(np.asarray(mesh.vertex_colors)[t].mean(axis=1)).astype(np.float32)
    else:
        albedo = np.tile(np.asarray(defaults.SCENE.albedo, np.float32), (len(t), 1))
    zeros = np.zeros(len(t), np.int32)
    return Scene(v, t, albedo, zeros, zeros.copy(), ("default",), (path.stem,), (str(path),))


def read_gltf(path: Path) -> Scene:
    import open3d as o3d

    with _native_output_silenced():
        model = o3d.io.read_triangle_model(str(path))
    if not model.meshes:
        raise InputError("no meshes could be read", path)
    verts, tris, albedo, mats, grps = [], [], [], [], []
    mat_names = [getattr(m, "name", "") or f"material{i}" for i, m in enumerate(model.materials)] or ["default"]
    grp_names = []
    offset = 0
    for gi, info in enumerate(model.meshes):
        v = np.asarray(info.mesh.vertices, np.float64)
        t = np.asarray(info.mesh.triangles, np.int64)
        mi = info.material_idx if 0 <= info.material_idx < len(model.materials) else -1
        base = np.asarray(model.materials[mi].base_color[:3], np.float32) if mi >= 0 else np.asarray(defaults.SCENE.albedo, np.float32)
        verts.append(v)
        tris.append(t + offset)
        offset += len(v)
        albedo.append(np.tile(base, (len(t), 1)))
        mats.append(np.full(len(t), max(mi, 0), np.int32))
        grps.append(np.full(len(t), gi, np.int32))
        grp_names.append(info.mesh_name or f"mesh{gi}")
    return Scene(np.concatenate(verts), np.concatenate(tris), np.concatenate(albedo), np.concatenate(mats),
                 np.concatenate(grps), tuple(mat_names), tuple(grp_names), (str(path),))


#: The extensions this module reads (skypoint.scene.load merges the tables).
READERS = {".ply": read_ply, ".gltf": read_gltf, ".glb": read_gltf}
