"""The sky-independent interreflection data of a database, beside its sky
visibility, so `relight` relights indirect_lux without sky rays
(skypoint/light/bounce_relight.py; docs/interreflection.md#relighting).

Stored: per point the chunk column bounce_receiver (int32: the receiver,
the patch side holding the point, whose gather it takes, as a direct
colouring's points do; its gather is cast from the mean of all the
database's points in it, where a direct colouring takes the first batch
holding any: the same rays wherever a receiver's points lie in one batch),
and in meta bounce_gathers the gathers themselves
(a JSON header: bounces, sizes, the patch layout's spacing) and
bounce_gathers_npz (base64 of BounceGathers.to_bytes()). They are written
in one transaction after the visibility's last batch, in this process
(not on a farm's workers): a killed pass leaves none and the next run
makes them.
"""
from __future__ import annotations

import base64
import json
import re

import numpy as np

from skypoint import defaults
from skypoint.db.store import PointDatabase
from skypoint.errors import DatabaseError
from skypoint.light.bounce_relight import BounceGathers
from skypoint.light.sky_basis import SkyBasis
from skypoint.scene import Scene

#: The per-point column: each point's receiver in the stored gathers.
COLUMN = "bounce_receiver"
#: Meta keys: the header (JSON) and the gathers (base64 npz).
META_KEY, DATA_KEY = "bounce_gathers", "bounce_gathers_npz"
_BOUNCES = re.compile(r"(\d+) bounces?\b")


def colouring_bounces(colouring: dict) -> int:
    """The bounces of a colouring (db.colourings() row), from its backend text (0: direct light only)."""
    m = _BOUNCES.search(colouring.get("backend") or "")
    return int(m.group(1)) if m else 0


def database_bounces(db: PointDatabase) -> int:
    """The bounces to store gathers for: the most of the database's colourings and defaults.BOUNCE.bounces."""
    return max([defaults.BOUNCE.bounces] + [colouring_bounces(c) for c in db.colourings()])


def stored_bounces(db: PointDatabase) -> int:
    """The most bounces the stored gathers relight (0: none stored, or points without a receiver)."""
    text = db.meta(META_KEY)
    if text is None:
        return 0
    try:
        depth = int(json.loads(text)["bounces"])
    except (ValueError, KeyError, TypeError):
        raise DatabaseError(f"meta {META_KEY} is not a bounce header this skypoint reads", db.path) from None
    have = db.chunks_with_column(COLUMN)
    return depth if all(c[0] in have for c in db.chunks()) else 0


def load_gathers(db: PointDatabase) -> BounceGathers:
    """The stored BounceGathers (DatabaseError when absent or unreadable)."""
    data = db.meta(DATA_KEY)
    if data is None:
        raise DatabaseError("the database stores no bounce gathers; run `skypoint visibility DB --bounces N`", db.path)
    try:
        return BounceGathers.from_bytes(base64.b64decode(data))
    except (ValueError, KeyError, OSError) as exc:
        raise DatabaseError(f"meta {DATA_KEY} is not bounce gathers this skypoint reads ({exc})", db.path) from None


def store_gathers(db: PointDatabase, scene: Scene, basis: SkyBasis, bounces: int) -> int:
    """Cast and store the gathers of `bounces` bounces for every point of
    `db` (opened "w") unless ones of at least as many are stored; returns
    the bounces stored (0 when bounces is 0)."""
    from skypoint.db.codec import decode_octahedral
    from skypoint.light.bounce import Interreflection, check_bounces
    from skypoint.light.bounce_relight import build_gathers
    from skypoint.light.rays import ray_caster
    from skypoint.light.sampling import model_corner, point_hash
    from skypoint.light.sky_visibility import cell_visibility

    bounces = check_bounces(bounces)
    have = stored_bounces(db)
    if bounces == 0 or have >= bounces:
        return have
    chunks = db.chunks()
    bounce = Interreflection(scene, None, bounces)
    rays = ray_caster(scene)
    try:
        per_chunk, positions = [], []
        for c in chunks:
            cols = db.read_chunk_columns(c[0], c[2], ("position", "normal_oct", "triangle"))
            pos = cols["position"].astype(np.float64)
            ss = bounce.slot_sides(pos, decode_octahedral(cols["normal_oct"]).astype(np.float64), cols["triangle"])
            per_chunk.append(ss)
            positions.append(pos)
        all_ss = np.concatenate(per_chunk) if per_chunk else np.empty(0, np.int64)
        receivers, which = np.unique(all_ss, return_inverse=True)
        pos = np.concatenate(positions) if positions else np.empty((0, 3))
        count = np.bincount(which, minlength=len(receivers))
        origins = np.column_stack([np.bincount(which, pos[:, a], len(receivers)) for a in range(3)]) \
            / np.maximum(count, 1)[:, None]

        def visibility(centres: np.ndarray, normals: np.ndarray) -> np.ndarray:
            return cell_visibility(rays, basis, centres, normals, point_hash(centres, model_corner(scene)))

        g = build_gathers(bounce, receivers, origins, visibility)
    finally:
        bounce.close()
    header = {"bounces": g.bounces, "receivers": int(len(g.receivers)), "nodes": int(len(g.nodes)),
              "entries": int(len(g.hit_node) + len(g.rec_node)), "gather_rays": g.gather_rays,
              "patch_rays": g.patch_rays, "patch_spacing_m": float(bounce.patches.spacing), "basis": basis.fingerprint()}
    meta = {META_KEY: json.dumps(header, sort_keys=True), DATA_KEY: base64.b64encode(g.to_bytes()).decode("ascii")}
    out = {c[0]: np.searchsorted(receivers, ss).astype(np.int32) for c, ss in zip(chunks, per_chunk)}
    db.write_chunk_column(COLUMN, "<i4", 1, out, meta)
    return g.bounces
