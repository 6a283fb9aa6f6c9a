"""`skypoint relight DB --sky SKY.toml`: a new colouring from the stored
sky-cell visibility (visibility.py), no sky rays cast; the sun's shadow is
one ray per point, from the origins a direct colouring casts it from.

The colouring is keyed like a direct one (colour.colouring_key) with the
method "relight" and the basis in the key, so it never takes a direct
colouring's key, and it is the latest (what play and export take) when it
ends: relighting a sky relit before renumbers that colouring as the latest.
Batches of whole chunks commit in one transaction each, so a killed relight
leaves no chunk half-written and resumes; until it completes the colouring
is incomplete, and readers keep taking the previous one.
"""
from __future__ import annotations

import types
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.db.store import PointDatabase, open_database
from skypoint.light.sky_basis import COLUMN, SkyBasis
from skypoint.preprocess.bounce_store import COLUMN as RECEIVER
from skypoint.preprocess.colour import batches, colouring_key
from skypoint.preprocess.visibility import database_scene, require_visibility
from skypoint.scene import Scene


@dataclass(frozen=True)
class RelightReport:
    """What relight_database did: status "relit", "resumed", "already relit"
    (the latest already) or "made latest"; seconds per stage ("read", "sun", "kernel", "write")."""

    key: str
    status: str
    points: int
    cells: int
    seconds: dict
    bounces: int = 0


def sky_for_database(db: PointDatabase, sky_path: str | Path):
    """(Sky, file text) of a sky file read where the database's scene lies
    (its origin and CRS), so a sun given by time takes the scene's place and
    a file's latitude/longitude more than a degree from it is an InputError."""
    from skypoint.sky.spec import sky_for_scene

    return sky_for_scene(sky_path, types.SimpleNamespace(origin=db.origin, crs=db.crs))


def relight_database(db: PointDatabase, sky, sky_toml: str, scene: Scene | None = None,
                     scene_loader: Callable[[], Scene] | None = None,
                     batch_points: int = defaults.PREPROCESS.colour_batch_points,
                     progress: Callable[[int, int], None] | None = None, rays=None,
                     bounces: int | None = None) -> RelightReport:
    """Colour every point of `db` (opened "w") under `sky` (its file text
    `sky_toml`, kept for playback) from the stored visibility. The scene is
    needed only for the sun's rays (a sky with a sun): `scene`, or
    scene_loader() called when first needed. DatabaseError (saying which
    command adds it) without complete visibility. rays: a ray engine of the
    scene to reuse for the sun (its BVH built once for many relights).
    bounces: interreflection bounces of the relit colouring, lit through the
    stored gathers (preprocess/bounce_store.py); None: the latest
    colouring's (defaults.BOUNCE.bounces without one); more than the stored
    gathers were made for is a DatabaseError saying which."""
    import time

    from skypoint.db.codec import decode_octahedral
    from skypoint.light.relight_kernel import relight_points, sky_light
    from skypoint.light.sky_visibility import sun_visible

    basis: SkyBasis = require_visibility(db)
    bounces = relight_bounces(db, bounces)
    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    key = colouring_key(sky.fingerprint(), False, None, basis.cells, None, method="relight",
                        basis=basis.fingerprint(), bounces=bounces)
    total = db.n_points
    seconds = {"read": 0.0, "sun": 0.0, "kernel": 0.0, "write": 0.0, "bounce": 0.0}
    have = db.find_colouring(key)
    if have is not None and have["completed"] is not None:
        latest = max(c["id"] for c in db.colourings())
        if have["id"] == latest:
            return RelightReport(key, "already relit", total, basis.cells, seconds, bounces)
        db.make_latest(int(have["id"]))
        return RelightReport(key, "made latest", total, basis.cells, seconds, bounces)
    if sun is not None and scene is None:
        scene = scene_loader() if scene_loader is not None else database_scene(db)
    if sun is not None and rays is None:
        from skypoint.light.rays import ray_caster

        rays = ray_caster(scene)
    light = sky_light(sky, basis)
    tb = time.perf_counter()
    receiver_lux = _receiver_light(db, light, sun, rays, bounces) if bounces else None
    seconds["bounce"] += time.perf_counter() - tb
    cid = db.begin_colouring(key, sky.fingerprint(), False, None, basis.cells, None, sky_toml,
                             f"relight ({basis.cells} cells, {basis.bits} bits"
                             + (f", {bounces} bounce{'s' if bounces > 1 else ''}" if bounces else "") + ")")
    done_chunks = db.coloured_chunks(cid)
    chunks = db.chunks()
    done = sum(c[2] for c in chunks if c[0] in done_chunks)
    if progress is not None:
        progress(done, total)
    for group in batches(chunks, batch_points):
        if all(c[0] in done_chunks for c in group):
            continue
        t0 = time.perf_counter()
        names = ("normal_oct", "albedo", COLUMN) + (("position",) if sun is not None else ()) \
            + ((RECEIVER,) if bounces else ())
        cols = [db.read_chunk_columns(c[0], c[2], names) for c in group]
        cat = {k: np.concatenate([c[k] for c in cols]) for k in cols[0]}
        del cols
        normals = decode_octahedral(cat["normal_oct"])
        t1 = time.perf_counter()
        lit = None
        if sun is not None:
            lit = sun_visible(rays, cat["position"].astype(np.float64), normals, sun)
        t2 = time.perf_counter()
        sky_lux, sun_lux, rgb = relight_points(cat[COLUMN], normals, cat["albedo"], light, lit)
        indirect = np.zeros(len(sky_lux), np.float32)
        if receiver_lux is not None:
            indirect = receiver_lux[cat[RECEIVER]].astype(np.float32)
            rgb = rgb + cat["albedo"].astype(np.float32) * (indirect[:, None] / np.float32(np.pi))
        t3 = time.perf_counter()
        out, s = {}, 0
        for c in group:
            sl = slice(s, s + c[2])
            out[c[0]] = {"sky_lux": sky_lux[sl], "sun_lux": sun_lux[sl], "rgb": rgb[sl], "indirect_lux": indirect[sl],
                         "elements_used": np.full(c[2], basis.cells, np.int32)}
            s += c[2]
        db.write_colours(cid, out)
        done += s
        t4 = time.perf_counter()
        for k, a, b in (("read", t0, t1), ("sun", t1, t2), ("kernel", t2, t3), ("write", t3, t4)):
            seconds[k] += b - a
        if progress is not None:
            progress(done, total)
    db.complete_colouring(cid)
    db.make_latest(cid)
    return RelightReport(key, "resumed" if done_chunks else "relit", total, basis.cells, seconds, bounces)


def relight_bounces(db: PointDatabase, bounces: int | None) -> int:
    """The bounces a relight of `db` takes (None: the latest colouring's, else
    defaults.BOUNCE.bounces), checked against the stored gathers: more than
    they were made for is a DatabaseError naming both and the command to run."""
    from skypoint.errors import DatabaseError
    from skypoint.light.bounce import check_bounces
    from skypoint.preprocess.bounce_store import colouring_bounces, stored_bounces

    if bounces is None:
        rows = db.colourings()
        bounces = colouring_bounces(max(rows, key=lambda c: c["id"])) if rows else defaults.BOUNCE.bounces
    bounces = check_bounces(bounces)
    have = stored_bounces(db)
    if bounces > have:
        raise DatabaseError(f"relighting with {bounces} bounce{'s' if bounces > 1 else ''} needs bounce gathers for "
                            f"them, the stored visibility has {'none' if have == 0 else f'gathers for {have}'}; run "
                            f"`skypoint visibility DB --bounces {bounces}` (or relight with --bounces {have})", db.path)
    return bounces


def _receiver_light(db: PointDatabase, light, sun, rays, bounces: int) -> np.ndarray:
    """(R,) float64 indirect lux of the stored receivers under `light` (SkyLight)
    after `bounces` bounces: the patches' sky light by the relight kernel on their
    stored visibility, the sun by one exact ray per patch, then the stored gathers."""
    from skypoint.light.bounce_relight import indirect_of
    from skypoint.light.relight_kernel import relight_points
    from skypoint.light.sky_visibility import sun_visible
    from skypoint.preprocess.bounce_store import load_gathers

    g = load_gathers(db)
    lit = sun_visible(rays, g.centres, g.normals, sun) if sun is not None else None
    grey = np.ones((len(g.nodes), 3), np.float32)
    sky_lux, sun_lux, _ = relight_points(g.vis, g.normals, grey, light, lit)
    return indirect_of(g, sky_lux.astype(np.float64) + sun_lux, bounces)


def relight(db_path: str | Path, sky: str | Path, scene: Scene | list[str] | None = None,
            progress: Callable[[int, int], None] | None = None, bounces: int | None = None) -> RelightReport:
    """The Python API of `skypoint relight`: colour the database at `db_path`
    under the sky file `sky` from its stored visibility. scene: a Scene, its
    files, or None (the files the database records, needed only for a sun)."""
    from skypoint.errors import DatabaseError

    if not Path(db_path).is_file():
        raise DatabaseError("no such database", db_path)
    db = open_database(db_path, "w")
    try:
        sky_obj, text = sky_for_database(db, sky)
        given = scene if isinstance(scene, Scene) else None
        files = None if isinstance(scene, Scene) or scene is None else [str(s) for s in scene]
        if given is not None:
            from skypoint.preprocess.visibility import check_scene

            check_scene(db, given)
        return relight_database(db, sky_obj, text, scene=given, scene_loader=lambda: database_scene(db, files),
                                progress=progress, bounces=bounces)
    finally:
        db.close()
