"""`skypoint visibility DB`: store each point's visibility of the fixed sky
basis (skypoint/light/sky_basis.py), what `relight` lights any sky from.

The batch computation is a pure function (visibility_batch: the scene and a
batch's point columns in, one uint8 array per chunk out), so a farm's
workers can run it; the write is a separate step, one transaction per
batch into the generic chunk_columns table (column sky_cells, no schema
change) with the basis in meta sky_basis, so a killed run resumes at the
first chunk without the column and ends with the bytes of an uninterrupted
one (the rays are keyed on each point's position, not on the batch).
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.db.store import PointDatabase
from skypoint.errors import DatabaseError, InputError
from skypoint.light.sky_basis import COLUMN, SkyBasis, basis_from_meta, sky_basis
from skypoint.scene import Scene

#: The meta key holding the basis (JSON of SkyBasis.meta()).
META_KEY = "sky_basis"
#: What to run to add the visibility, for error messages.
HOW_TO_ADD = "run `skypoint visibility DB` (or `skypoint preprocess ... --relightable`) first"


@dataclass(frozen=True)
class VisibilityReport:
    """What compute_visibility did: status "computed", "resumed" or "already computed"."""

    status: str
    points: int
    cells: int
    bits: int
    bytes_per_point: int
    #: the most bounces the stored gathers relight (0: none stored)
    bounces: int = 0


def stored_basis(db: PointDatabase) -> SkyBasis | None:
    """The SkyBasis of the database's stored visibility (None: never computed);
    DatabaseError for a meta value this skypoint does not read."""
    text = db.meta(META_KEY)
    if text is None:
        return None
    try:
        return basis_from_meta(json.loads(text))
    except (ValueError, KeyError, TypeError) as exc:
        raise DatabaseError(f"meta {META_KEY} is not a sky basis this skypoint reads ({exc})", db.path) from None


def require_visibility(db: PointDatabase) -> SkyBasis:
    """The stored basis when every chunk holds its visibility; DatabaseError
    saying which command adds it otherwise."""
    basis = stored_basis(db)
    if basis is None:
        raise DatabaseError(f"the database has no sky visibility; {HOW_TO_ADD}", db.path)
    chunks = db.chunks()
    have = db.chunks_with_column(COLUMN)
    missing = sum(c[2] for c in chunks if c[0] not in have)
    if missing:
        raise DatabaseError(f"the sky visibility is incomplete ({missing} of {db.n_points} points missing); rerun "
                            "`skypoint visibility DB` to finish it", db.path)
    return basis


def check_scene(db: PointDatabase, scene: Scene) -> None:
    """DatabaseError unless `scene` is the one the database was made from."""
    have = db.meta("scene_fingerprint")
    if have is not None and have != scene.fingerprint():
        raise DatabaseError(f"made from another scene (fingerprint {have}, this scene {scene.fingerprint()}); give "
                            "the scene files (and --materials, --scene-lod) preprocess was given", db.path)


def database_scene(db: PointDatabase, paths: list[str] | None = None, lod: str | None = None,
                   materials: str | None = None) -> Scene:
    """The scene of a database: `paths` if given, else its meta scene_sources
    (as recorded, then beside the database); checked against its fingerprint."""
    from skypoint.scene import load_scene

    if not paths:
        sources = json.loads(db.meta("scene_sources", "[]") or "[]")
        if not sources:
            raise DatabaseError("the database records no scene files; give them as SCENE arguments", db.path)
        paths = []
        for s in sources:
            p = Path(s)
            if not p.exists() and not p.is_absolute() and (db.path.parent / p).exists():
                p = db.path.parent / p
            if not p.exists():
                raise InputError(f"the database's scene file is gone ({s}); give the scene files as SCENE arguments",
                                 db.path)
            paths.append(str(p))
    scene = load_scene(paths, lod=lod, materials=materials)
    check_scene(db, scene)
    return scene


def visibility_batch(scene: Scene, basis: SkyBasis, columns: dict[str, np.ndarray], rays=None) -> np.ndarray:
    """(n, bytes_per_point) uint8 sky-cell visibility of a batch's points from
    their stored columns (position (n, 3) float32 local, normal_oct (n, 2)
    int16): a pure function of its inputs. rays: a ray engine of `scene`
    to reuse (skypoint.light.rays.ray_caster), else one is built."""
    from skypoint.db.codec import decode_octahedral
    from skypoint.light.rays import ray_caster
    from skypoint.light.sampling import model_corner, point_hash
    from skypoint.light.sky_visibility import cell_visibility

    rays = rays if rays is not None else ray_caster(scene)
    points = np.asarray(columns["position"], np.float64)
    normals = decode_octahedral(columns["normal_oct"]).astype(np.float64)
    return cell_visibility(rays, basis, points, normals, point_hash(points, model_corner(scene)))


@dataclass(frozen=True)
class VisibilityJob:
    """The visibility pass as a farm job (skypoint.preprocess.farm.BatchJob):
    the ray engine built once per worker, visibility_batch per batch."""

    scene: Scene
    basis: SkyBasis

    def open(self):
        from skypoint.light.rays import ray_caster

        return ray_caster(self.scene)

    def run(self, rays, columns: dict[str, np.ndarray]) -> np.ndarray:
        return visibility_batch(self.scene, self.basis, columns, rays)

    def close(self, rays) -> None:
        return None


def compute_visibility(db: PointDatabase, scene: Scene, *, cells: int | None = None, bits: int | None = None,
                       batch_points: int = defaults.RELIGHT.batch_points,
                       progress: Callable[[int, int], None] | None = None,
                       stop_after: int | None = None, farm=None, bounces: int | None = None) -> VisibilityReport:
    """Store the sky-cell visibility of every point of `db` (opened "w"),
    resuming where a previous run stopped. cells, bits: the basis of a first
    run (defaults.RELIGHT); a database that has one keeps it, and another
    asked for is a DatabaseError. stop_after: at most this many batches (tests).
    farm: a skypoint.preprocess.farm.start_farm() whose workers cast the rays
    (None: in this process); the batches are written here either way.
    bounces: the most bounces relight may take from it (the sky-independent
    gathers, preprocess/bounce_store.py); None: the most of the database's
    colourings and defaults.BOUNCE.bounces; 0: no gathers."""
    from skypoint.preprocess.colour import batches
    from skypoint.preprocess.farm import run_batches

    check_scene(db, scene)
    have = stored_basis(db)
    want_cells = defaults.RELIGHT.cells if cells is None else int(cells)
    want_bits = defaults.RELIGHT.bits if bits is None else int(bits)
    if have is not None and (cells is not None and have.cells != want_cells
                             or bits is not None and have.bits != want_bits):
        raise DatabaseError(f"holds sky visibility on {have.cells} cells of {have.bits} bits, not {want_cells} of "
                            f"{want_bits}; use another --db or the stored basis", db.path)
    try:
        basis = have if have is not None else sky_basis(want_cells, want_bits)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    meta = {META_KEY: json.dumps(basis.meta(), sort_keys=True)}
    chunks = db.chunks()
    done_ids = db.chunks_with_column(COLUMN)
    total = db.n_points
    done = sum(c[2] for c in chunks if c[0] in done_ids)
    report = VisibilityReport("already computed" if have is not None and done == total else
                              "resumed" if done_ids else "computed", total, basis.cells, basis.bits,
                              basis.bytes_per_point)
    if progress is not None:
        progress(done, total)
    if have is None and not chunks:
        db.set_meta(meta)
    todo = [g for g in batches(chunks, batch_points) if not all(c[0] in done_ids for c in g)]
    if stop_after is not None:
        todo = todo[:stop_after]
    state = {"done": done}

    def load(group):
        cols = [db.read_chunk_columns(c[0], c[2], ("position", "normal_oct")) for c in group]
        return {k: np.concatenate([c[k] for c in cols]) for k in cols[0]}

    def write(key, vis: np.ndarray) -> None:
        group = groups[key]
        out, s = {}, 0
        for c in group:
            out[c[0]] = vis[s:s + c[2]]
            s += c[2]
        db.write_chunk_column(COLUMN, "|u1", basis.bytes_per_point, out, meta)
        state["done"] += s
        if progress is not None:
            progress(state["done"], total)

    groups = {i: g for i, g in enumerate(todo)}
    run_batches(farm, VisibilityJob(scene, basis), [(i, (lambda g=g: load(g))) for i, g in groups.items()], write)
    from skypoint.preprocess.bounce_store import database_bounces, store_gathers

    if state["done"] < total:                      # stopped early: the gathers come with the complete pass
        return report
    want = database_bounces(db) if bounces is None else int(bounces)
    depth = store_gathers(db, scene, basis, want)
    return dataclasses.replace(report, bounces=depth)
