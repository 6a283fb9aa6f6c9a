"""Colouring a point database (paper §4.2): light every stored point with the
sky and the sun, with the LOD decided at the point's nearest approach to the
camera trajectory, and store sky_lux, sun_lux, linear rgb and elements_used,
and with bounces > 0 the interreflected light indirect_lux (skypoint/light/bounce.py).

A colouring is keyed by the sky's fingerprint and the LOD settings; the same
key again is a no-op, another key recolours the same points. Work goes in
batches of whole point chunks (about defaults.PREPROCESS.colour_batch_points points), each batch
committed in one transaction, so an interrupted colouring resumes where it
stopped. The illuminance function is a parameter so that tests (and a farm of
workers) can supply their own.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Callable

import numpy as np

from skypoint import defaults
from skypoint.db.store import PointDatabase
from skypoint.light.result import Illuminance, LodInputs
from skypoint.preprocess.farm import FarmStats, run_batches
from skypoint.scene import Scene

if TYPE_CHECKING:
    from skypoint.preprocess.dask_farm import DaskFarm

Illuminate = Callable[..., Illuminance]


@dataclass(frozen=True)
class ColourReport:
    """What colour_database did: status is "coloured", "resumed" or "already coloured"."""

    key: str
    status: str
    points: int
    elements: int
    mu: float | None


def colouring_key(sky_fingerprint: str, lod: bool, mu: float | None, elements: int, epsilon: float | None,
                  residual: str = "auto", method: str = "direct", basis: str | None = None, bounces: int = 0) -> str:
    """Stable key of a colouring: the sky and every setting that changes the light
    (residual: the LOD residual estimator, in the key unless "auto", so keys
    made before it existed still match; method: "direct" (rays per colouring)
    or "relight" (from stored sky visibility on the basis of fingerprint
    `basis`), in the key unless "direct", so a relit colouring never takes
    a direct one's key; bounces, in it when > 0)."""
    eps = None if epsilon is None or not np.isfinite(epsilon) else float(f"{epsilon:.9g}")
    fields = {"sky": sky_fingerprint, "lod": bool(lod), "mu": None if not lod or mu is None else
              float(f"{mu:.9g}"), "elements": int(elements), "epsilon": eps}
    if lod and residual != "auto":
        fields["residual"] = residual
    if method != "direct":
        fields["method"] = method
        fields["basis"] = basis
    if bounces > 0:
        fields["bounces"] = int(bounces)
    text = json.dumps(fields, sort_keys=True)
    return f"{sky_fingerprint}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def batches(chunks: list[tuple[int, int, int, int]], limit: int) -> list[list[tuple[int, int, int, int]]]:
    """Consecutive chunks grouped into batches of at most `limit` points (a
    bigger chunk is a batch of its own). Depends only on the chunk list, so a
    resumed colouring batches exactly as an uninterrupted one."""
    out: list[list] = []
    size = 0
    for c in chunks:
        if not out or size + c[2] > limit:
            out.append([])
            size = 0
        out[-1].append(c)
        size += c[2]
    return out


def colour_database(db: PointDatabase, scene: Scene, sky, sky_toml: str, *, lod: bool = True,
                    mu: float | None = None, elements: int | None = None, epsilon: float | None = None,
                    backend: str = "auto", residual: str = "auto", illuminate: Illuminate | None = None,
                    batch_points: int = defaults.PREPROCESS.colour_batch_points,
                    progress: Callable[[int, int], None] | None = None, farm: DaskFarm | None = None,
                    stats: FarmStats | None = None, bounces: int = defaults.BOUNCE.bounces) -> ColourReport:
    """Colour every point of `db` under `sky` (a skypoint.sky.Sky whose file
    text is `sky_toml`); progress(done, total) counts points. illuminate:
    a function like compute_illuminance (tests, farms); None keeps one
    IlluminanceEngine for all batches. residual: the engine's LOD residual
    estimator (IlluminanceEngine's residual: "auto", "sampled", "pooled", ...).
    farm: a skypoint.preprocess.farm.start_farm() whose workers light the
    batches (None: this process); stats: filled with per-batch seconds.
    bounces: interreflection bounces on top of the direct light (0: none, the paper's)."""
    from skypoint.light.bounce import check_bounces
    from skypoint.backends import choose_backend, default_residual
    from skypoint.sky import split_sky

    bounces = check_bounces(bounces)
    sky_elements = split_sky(sky, elements=elements, epsilon=epsilon)
    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    default = default_residual(backend)
    if residual == default:
        residual = "auto"           # the same colouring (and key) as the default's
    if lod and mu is None:
        from skypoint.light.lod import default_mu

        # the default mu depends on the residual estimator
        mu = default_mu(sky_elements, sun, default if residual == "auto" else residual)
    eps = float(sky_elements.epsilon) if np.isfinite(sky_elements.epsilon) else None
    key = colouring_key(sky.fingerprint(), lod, mu, len(sky_elements), eps, residual, bounces=bounces)
    have = db.find_colouring(key)
    total = db.n_points
    if have is not None and have["completed"] is not None:
        return ColourReport(key, "already coloured", total, len(sky_elements), mu)
    cid = db.begin_colouring(key, sky.fingerprint(), lod, mu if lod else None, len(sky_elements), eps,
                             sky_toml, (backend if residual == "auto" or not lod else f"{backend}, {residual} residual")
                             + (f", {bounces} bounce{'s' if bounces > 1 else ''}" if bounces else ""))
    done_chunks = db.coloured_chunks(cid)
    chunks = db.chunks()
    done = sum(c[2] for c in chunks if c[0] in done_chunks)
    if progress is not None:
        progress(done, total)
    path = db.camera_path()
    omega = path.centre_pixel_solid_angle
    sun_colour = np.zeros(3) if sun is None else np.asarray(sun.colour, np.float64)
    # "auto" resolved here: a worker with other GL would otherwise light this colouring's key with another backend
    job = ColourJob(scene, sky_elements, sun, choose_backend(backend), mu if lod else None, omega, illuminate, residual, lod,
                    sun_colour, sky if bounces else None, bounces)
    todo = [g for g in batches(chunks, batch_points) if not all(c[0] in done_chunks for c in g)]

    def write(i: int, light: dict[str, np.ndarray]) -> None:
        nonlocal done
        done += write_batch(db, cid, todo[i], light)
        if progress is not None:
            progress(done, total)

    run_batches(farm, job, [(i, partial(read_batch, db, g, lod)) for i, g in enumerate(todo)], write, stats)
    db.complete_colouring(cid)
    return ColourReport(key, "resumed" if done_chunks else "coloured", total, len(sky_elements), mu)


class _Lighter:
    """One illuminance engine for the whole colouring (its shadow-map
    programs, BVH and element tables are built once, not per batch), or the
    caller's `illuminate` function."""

    def __init__(self, scene, elements, sun, backend: str, mu: float | None, omega: float,
                 illuminate: Illuminate | None, residual: str = "auto", sky=None, bounces: int = 0):
        self.scene, self.elements, self.sun, self.backend, self.mu, self.omega = scene, elements, sun, backend, mu, omega
        self.residual = residual
        self.illuminate = illuminate
        self.engine = None
        self.bounce = None
        if bounces > 0:
            from skypoint.light.bounce import Interreflection

            self.bounce = Interreflection(scene, sky, bounces)
        if illuminate is None:
            from skypoint.backends import IlluminanceEngine

            self.engine = IlluminanceEngine(scene, elements, sun, backend, mu=mu, pixel_solid_angle=omega,
                                            residual=residual)

    def __call__(self, points: np.ndarray, normals: np.ndarray, lod: LodInputs | None) -> Illuminance:
        if self.engine is not None:
            return self.engine.evaluate(points, normals, lod)
        return self.illuminate(self.scene, self.elements, self.sun, points, normals, lod, backend=self.backend,
                               mu=self.mu, pixel_solid_angle=self.omega, residual=self.residual)

    def indirect(self, points: np.ndarray, normals: np.ndarray, triangles: np.ndarray) -> np.ndarray:
        """(N,) interreflected lux of points on triangles (zeros without bounces)."""
        return np.zeros(len(points)) if self.bounce is None else self.bounce.indirect(points, normals, triangles)

    def close(self) -> None:
        if self.engine is not None:
            self.engine.close()
        if self.bounce is not None:
            self.bounce.close()


@dataclass(frozen=True, eq=False)
class ColourJob:
    """The colouring as a skypoint.preprocess.farm.BatchJob: what a worker
    needs to light any batch (it travels to each worker once)."""

    scene: Scene
    elements: object
    sun: object
    backend: str
    mu: float | None
    omega: float
    illuminate: Illuminate | None
    residual: str
    lod: bool
    sun_colour: np.ndarray
    sky: object = None
    bounces: int = 0

    def open(self) -> _Lighter:
        return _Lighter(self.scene, self.elements, self.sun, self.backend, self.mu, self.omega, self.illuminate,
                        self.residual, self.sky, self.bounces)

    def run(self, light_of: _Lighter, cat: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return light_batch(cat, light_of, self.lod, self.sun_colour)

    def close(self, light_of: _Lighter) -> None:
        light_of.close()


#: The point columns the colouring reads.
BATCH_COLUMNS = ("position", "normal_oct", "albedo", "triangle", "footprint", "nearest_distance", "cos_view")


def read_batch(db: PointDatabase, group: list[tuple[int, int, int, int]], lod: bool = True) -> dict[str, np.ndarray]:
    """The columns of the chunks `group`, concatenated (the LOD's only with lod)."""
    names = BATCH_COLUMNS if lod else BATCH_COLUMNS[:4]
    cols = [db.read_chunk_columns(c[0], c[2], names) for c in group]
    return {k: np.concatenate([c[k] for c in cols]) for k in cols[0]}


def light_batch(cat: dict[str, np.ndarray], light_of: _Lighter, lod: bool,
                sun_colour: np.ndarray) -> dict[str, np.ndarray]:
    """The colour columns (schema.COLOUR_COLUMNS, in their stored dtypes) of
    a batch's points from their columns: pure, so a worker can run it."""
    from skypoint.db import schema
    from skypoint.db.codec import decode_octahedral

    normals = decode_octahedral(cat["normal_oct"]).astype(np.float64)
    # the LOD inputs of paper §4.2: nearest approach d_p, footprint and |cos|
    # there (M_p = footprint * cos_view); alpha = 1 / the path's pixel solid angle
    lod_in = LodInputs(cat["nearest_distance"].astype(np.float64), cat["footprint"].astype(np.float64),
                       cat["cos_view"].astype(np.float64)) if lod else None
    light = light_of(cat["position"].astype(np.float64), normals, lod_in)
    indirect = light_of.indirect(cat["position"].astype(np.float64), normals, cat["triangle"])
    rgb = cat["albedo"].astype(np.float64) * (np.asarray(light.sky_rgb, np.float64)
                                              + np.asarray(light.sun_lux, np.float64)[:, None] * sun_colour
                                              + indirect[:, None]) / np.pi
    out = {"sky_lux": light.sky_lux, "sun_lux": light.sun_lux, "rgb": rgb, "elements_used": light.elements_used,
           "indirect_lux": indirect}
    # the stored dtypes here, not in the writer: half the bytes back from a worker, the same values
    return {k: np.asarray(v, schema.COLOUR_COLUMNS[k][0]) for k, v in out.items()}


def write_batch(db: PointDatabase, cid: int, group: list[tuple[int, int, int, int]],
                light: dict[str, np.ndarray]) -> int:
    """Commit a batch's colour columns (light_batch's) per chunk in one
    transaction; returns the number of points."""
    out, s = {}, 0
    for c in group:
        sl = slice(s, s + c[2])
        out[c[0]] = {k: v[sl] for k, v in light.items()}
        s += c[2]
    db.write_colours(cid, out)
    return s
