"""Wavefront OBJ + MTL reader.

Written here rather than through open3d because open3d's OBJ reader keeps
neither groups nor per-face material names as labels and reports no line
numbers for malformed files; this reader keeps `g`/`o` groups and `usemtl`
materials per triangle, takes `Kd` as albedo and fan-triangulates n-gons.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.scene.core import Scene

#: Kd is a reflectance: a surface cannot reflect more light than reaches it, nor less than none;
#: and below 1, since between surfaces reflecting all of it interreflection would never converge
#: (the bounce series sums (rho F)^k, skypoint/light/bounce.py).
KD_RANGE = (0.0, 1.0)


def read_mtl(path: Path) -> dict[str, tuple[float, float, float]]:
    """Material name -> Kd (linear RGB) from an MTL file."""
    kd: dict[str, tuple[float, float, float]] = {}
    current = None
    for lineno, line in _logical_lines(path.read_text(errors="replace")):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "newmtl":
            current = " ".join(parts[1:])
            kd.setdefault(current, defaults.SCENE.albedo)
        elif parts[0] == "Kd" and current is not None:
            try:
                rgb = tuple(float(x) for x in parts[1:4])
            except ValueError:
                raise InputError(f"malformed Kd '{line.strip()}'", path, lineno) from None
            if len(rgb) == 1:
                rgb = rgb * 3
            if len(rgb) != 3:
                raise InputError(f"Kd needs 3 numbers, got '{line.strip()}'", path, lineno)
            if not all(KD_RANGE[0] <= c < KD_RANGE[1] for c in rgb):  # False for NaN too
                raise InputError(f"Kd must be 3 finite reflectances in [{KD_RANGE[0]:g}, {KD_RANGE[1]:g}) "
                                 f"(an error, not clamped: at {KD_RANGE[1]:g} or more the light bouncing "
                                 f"between surfaces would not converge), got '{line.strip()}'", path, lineno)
            kd[current] = rgb  # type: ignore[assignment]
    return kd


def read_obj(path: Path) -> Scene:
    """Read an OBJ file (and the MTL files it names) into a Scene."""
    text = path.read_text(errors="replace")
    vert_tokens: list[str] = []
    n_vertices = 0
    faces: list[list[int]] = []      # vertex indices per polygon (0-based, resolved)
    face_mat: list[int] = []
    face_grp: list[int] = []
    mat_names: list[str] = ["default"]
    grp_names: list[str] = [path.stem]
    mat_index = {"default": 0}
    grp_index = {path.stem: 0}
    cur_mat, cur_grp = 0, 0
    materials: dict[str, tuple[float, float, float]] = {}

    for lineno, line in _logical_lines(text):
        # statements split on any whitespace (tabs, leading blanks), as other OBJ readers do
        parts = line.split(None, 1)
        if not parts or parts[0][0] == "#":
            continue
        head, rest = parts[0], (parts[1] if len(parts) > 1 else "")
        if head == "v":
            xyz = rest.split()
            if len(xyz) < 3:
                raise InputError(f"vertex needs 3 coordinates, got '{line.strip()}'", path, lineno)
            vert_tokens.extend(xyz[:3])
            n_vertices += 1
        elif head == "f":
            poly = []
            for tok in rest.split():
                try:
                    idx = int(tok.split("/", 1)[0])
                except ValueError:
                    raise InputError(f"malformed face '{line.strip()}'", path, lineno) from None
                idx = idx - 1 if idx > 0 else n_vertices + idx
                if idx < 0 or idx >= n_vertices or tok.startswith("0"):
                    raise InputError(f"face index {tok.split('/')[0]} out of range (1..{n_vertices} defined so far)",
                                     path, lineno)
                poly.append(idx)
            if len(poly) < 3:
                raise InputError(f"face needs at least 3 vertices, got '{line.strip()}'", path, lineno)
            faces.append(poly)
            face_mat.append(cur_mat)
            face_grp.append(cur_grp)
        elif head == "usemtl":
            name = rest.strip() or "default"
            cur_mat = mat_index.setdefault(name, len(mat_names))
            if cur_mat == len(mat_names):
                mat_names.append(name)
        elif head in ("g", "o"):
            name = rest.strip() or path.stem
            cur_grp = grp_index.setdefault(name, len(grp_names))
            if cur_grp == len(grp_names):
                grp_names.append(name)
        elif head == "mtllib":
            for name in rest.split():
                mtl = path.parent / name
                if mtl.is_file():
                    materials.update(read_mtl(mtl))
                else:
                    warnings.warn(f"{path}:{lineno}: material library '{name}' not found; default albedo used",
                                  stacklevel=2)
        elif head in ("vt", "vn", "vp", "s", "l", "p", "") or head.startswith("#"):
            continue
        else:
            continue  # other statements (curv, surf, cstype ...) carry no triangles

    try:
        vertices = np.array(vert_tokens, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        bad = next(i for i, t in enumerate(vert_tokens) if not _is_float(t))
        raise InputError(f"vertex {bad // 3 + 1} has a non-numeric coordinate '{vert_tokens[bad]}'", path) from None
    if not faces:
        raise InputError("the scene has no faces", path)
    tris, tri_face = _triangulate(faces)
    mats = np.asarray(face_mat, np.int32)[tri_face]
    grps = np.asarray(face_grp, np.int32)[tri_face]
    lut = np.array([materials.get(n, defaults.SCENE.albedo) for n in mat_names], np.float32)
    return Scene(vertices, tris, lut[mats], mats, grps, tuple(mat_names), tuple(grp_names), (str(path),))


def _logical_lines(text: str):
    """(line number, line) pairs, a line ending in a backslash joined to the
    next (numbered by its first line)."""
    lines = enumerate(text.splitlines(), 1)
    if "\\" not in text:
        yield from lines
        return
    pending, start = "", 0
    for lineno, line in lines:
        if not pending:
            start = lineno
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        yield start, pending + line
        pending = ""
    if pending:
        yield start, pending


def _triangulate(faces: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """Fan-triangulate polygons; returns (T, 3) indices and each triangle's face."""
    sizes = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
    if np.all(sizes == 3):
        return np.array(faces, dtype=np.int64), np.arange(len(faces))
    flat = np.fromiter((i for f in faces for i in f), dtype=np.int64, count=int(sizes.sum()))
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    n_tris = sizes - 2
    tri_face = np.repeat(np.arange(len(faces)), n_tris)
    k = np.arange(int(n_tris.sum())) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris)  # fan index in its face
    base = starts[tri_face]
    tris = np.stack([flat[base], flat[base + k + 1], flat[base + k + 2]], axis=1)
    return tris, tri_face


def _is_float(token: str) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def write_obj(scene: Scene, path: Path) -> None:
    """Write a Scene as OBJ + MTL (one usemtl per material, Kd = albedo), in
    world coordinates (vertices + origin)."""
    path = Path(path)
    mtl = path.with_suffix(".mtl")
    order = np.argsort(scene.material, kind="stable")
    with open(mtl, "w") as f:
        for m, name in enumerate(scene.material_names):
            sel = scene.material == m
            kd = scene.albedo[sel][0] if np.any(sel) else np.asarray(defaults.SCENE.albedo)
            f.write(f"newmtl {name}\nKd {kd[0]:.4f} {kd[1]:.4f} {kd[2]:.4f}\n\n")
    with open(path, "w") as f:
        f.write(f"# skypoint scene: {scene.n_triangles} triangles\nmtllib {mtl.name}\n")
        world = scene.vertices + np.asarray(scene.origin, np.float64) if any(scene.origin) else scene.vertices
        np.savetxt(f, world, fmt="v %.4f %.4f %.4f")
        tris = scene.triangles[order] + 1
        mats = scene.material[order]
        cuts = np.flatnonzero(np.diff(mats)) + 1
        for chunk, m in zip(np.split(tris, cuts), mats[np.concatenate([[0], cuts])] if len(mats) else []):
            f.write(f"usemtl {scene.material_names[m]}\n")
            np.savetxt(f, chunk, fmt="f %d %d %d")


#: The extensions this module reads (skypoint.scene.load merges the tables).
READERS = {".obj": read_obj}
