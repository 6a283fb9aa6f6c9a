"""Interreflection for relighting: the part of the bounce that does not
depend on the sky, stored once, and the bounce of any sky lit from it
(docs/interreflection.md#relighting).

The gathers of skypoint/light/bounce.py (which patch sides each receiver, a
patch side holding database points, and each patch side a bounce passes
through sees) are fixed by the scene and the points; only the patches'
direct light changes with the sky. So `build_gathers` casts those rays once
for `bounces` bounces and keeps, per receiver and per patch side, the
distinct sides it hit with their ray counts (bounded per patch: at most
gather_rays or patch_rays entries, never a points x points array), plus
each involved patch side's sky-cell visibility on the relight basis. A new
sky then costs the relight kernel on the patches, one exact sun ray per
patch and sparse sums (`indirect_of`): no sky rays.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, fields

import numpy as np

from skypoint.jit import numba


@dataclass(frozen=True)
class BounceGathers:
    """The sky-independent bounce data of a database.

    bounces: the most bounces it lights; gather_rays, patch_rays: the rays
    behind the counts (a ray that reached the sky counts in no entry).
    nodes (M,) int64: the patch sides (slot-sides) involved; centres (M, 3)
    float64 and normals (M, 3) float32 where their light is taken; rho (M,)
    float32 luminance albedo; vis (M, bytes_per_point) uint8 their sky-cell
    visibility. hit_ptr (M + 1,), hit_node (H,) int32, hit_count (H,) uint16:
    the node each node's patch rays hit (empty rows: never needed beyond
    its direct light). rec_ptr (R + 1,), rec_node, rec_count: the same for
    the receivers' gather rays; receivers (R,) int64 their slot-sides.
    """

    bounces: int
    gather_rays: int
    patch_rays: int
    nodes: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    rho: np.ndarray
    vis: np.ndarray
    hit_ptr: np.ndarray
    hit_node: np.ndarray
    hit_count: np.ndarray
    receivers: np.ndarray
    rec_ptr: np.ndarray
    rec_node: np.ndarray
    rec_count: np.ndarray

    def to_bytes(self) -> bytes:
        """A compressed npz of every field."""
        buf = io.BytesIO()
        np.savez_compressed(buf, **{f.name: np.asarray(getattr(self, f.name)) for f in fields(self)})
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> "BounceGathers":
        with np.load(io.BytesIO(data)) as z:
            kw = {f.name: z[f.name] for f in fields(cls)}
        for name in ("bounces", "gather_rays", "patch_rays"):
            kw[name] = int(kw[name])
        return cls(**kw)


def _sparse_rows(hits: np.ndarray, index_of: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR (ptr, node, count) of the distinct hit slot-sides of each row of
    hits (rows of k), mapped to node numbers by a sorted index_of."""
    hits = hits.reshape(-1, k)
    rows = np.repeat(np.arange(len(hits), dtype=np.int64), k)
    flat = hits.ravel()
    keep = flat >= 0
    pair = np.unique(np.column_stack([rows[keep], np.searchsorted(index_of, flat[keep])]), axis=0,
                     return_counts=True)
    (pairs, counts) = pair
    ptr = np.zeros(len(hits) + 1, np.int64)
    np.add.at(ptr, pairs[:, 0] + 1, 1)
    return np.cumsum(ptr), pairs[:, 1].astype(np.int32), counts.astype(np.uint16)


def build_gathers(bounce, receivers: np.ndarray, origins: np.ndarray, visibility) -> BounceGathers:
    """The gathers of `bounce` (a skypoint.light.bounce.Interreflection made
    with sky None, its bounces the most to store) for receivers (R,) slot-sides
    gathering from origins (R, 3); visibility(centres, normals) -> (M, bytes)
    uint8 the sky-cell visibility of the involved patch sides."""
    receivers = np.asarray(receivers, np.int64)
    k = bounce.side ** 2
    rec_hits = np.concatenate([bounce.receiver_hits(receivers[s:s + bounce.chunk], origins[s:s + bounce.chunk])
                               for s in range(0, len(receivers), bounce.chunk)]) if len(receivers) else \
        np.empty(0, np.int64)
    frontier = np.unique(rec_hits[rec_hits >= 0])
    involved = [frontier]
    with_hits: list[np.ndarray] = []
    for _ in range(bounce.bounces - 1):              # depth bounces-1 .. 1 need their patches' gathers
        if not len(frontier):
            break
        hits = bounce.patch_hits(frontier)
        with_hits.append(frontier)
        frontier = np.unique(hits[hits >= 0])
        involved.append(frontier)
    nodes = np.unique(np.concatenate(involved)) if involved else np.empty(0, np.int64)
    gathered = np.unique(np.concatenate(with_hits)) if with_hits else np.empty(0, np.int64)
    kp = bounce.patch_side ** 2
    full = np.full((len(nodes), kp), -1, np.int64)
    if len(gathered):
        full[np.searchsorted(nodes, gathered)] = bounce.patch_hits(gathered)
    hit_ptr, hit_node, hit_count = _sparse_rows(full, nodes, kp)
    rec_ptr, rec_node, rec_count = _sparse_rows(rec_hits, nodes, k)
    centres, normals = bounce.centres(nodes)
    return BounceGathers(bounce.bounces, k, kp, nodes, centres, normals.astype(np.float32),
                         bounce.albedo(nodes).astype(np.float32), visibility(centres, normals),
                         hit_ptr, hit_node, hit_count, receivers, rec_ptr, rec_node, rec_count)


@numba.njit(parallel=True, cache=True)
def _spmv(ptr, node, count, value, k, out):
    """out[r] = sum over row r's entries of count x value[node] / k."""
    for r in numba.prange(len(ptr) - 1):
        acc = 0.0
        for e in range(ptr[r], ptr[r + 1]):
            acc += count[e] * value[node[e]]
        out[r] = acc / k


def indirect_of(g: BounceGathers, direct: np.ndarray, bounces: int) -> np.ndarray:
    """(R,) float64 indirect lux at each receiver after `bounces` (1..g.bounces)
    bounces, from the nodes' direct light direct (M,) lux (sky + sun), as
    Interreflection gathers it: value_0 = rho E, value_d = rho (E + gather of
    value_{d-1}), the receiver's light the gather of value_{bounces-1}."""
    if not 1 <= bounces <= g.bounces:
        raise ValueError(f"the gathers light 1..{g.bounces} bounces, not {bounces}")
    e = np.asarray(direct, np.float64)
    rho = g.rho.astype(np.float64)
    value = rho * e
    gathered = np.zeros(len(e))
    for _ in range(bounces - 1):
        _spmv(g.hit_ptr, g.hit_node, g.hit_count, value, g.patch_rays, gathered)
        value = rho * (e + gathered)
    out = np.zeros(len(g.receivers))
    _spmv(g.rec_ptr, g.rec_node, g.rec_count, value, g.gather_rays, out)
    return out
