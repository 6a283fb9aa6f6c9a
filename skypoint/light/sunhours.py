"""Hours of direct sun per point on one day (EN 17037, BRE 209; docs/sunhours.md).

A point has the sun at a sample time when the sun is above the minimum
altitude, the point faces it (n . s > 0) and the ray from the point towards it
hits nothing. The day is cut into samples of one step each (the sun at each
step's middle); a point's hours are step x its sunlit samples.

Facing and altitude cost a dot product, so they are found exactly at every
sample; only the shadow needs rays. Within each run of samples where a point
faces the sun, rays go at the run's ends and at every `coarse`-th sample of
the day (one grid for every point, so a packet's rays share a direction);
where two neighbouring rays disagree the interval is bisected down to one
sample, so each shadow edge costs ~log2(coarse) rays more. A shadow that
starts and ends between two grid rays is missed: what `coarse` trades
(docs/sunhours.md#accuracy). coarse=1 casts a ray at every facing sample:
the plain count.

Chunked over points (chunk_points at a time). With the embree engine one
compiled loop does a chunk (_fused): tasks of TASK_POINTS points send their
grid rays time by time in 16-ray packets and bisect in rounds, with no ray
buffers; with open3d the rays go through buffers and numpy (_chunk_counts).
Both cast the same rays and count the same.
"""
from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Callable

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.embree import PACKET, lane_visible, new_packet, set_ray, trace_packet
from skypoint.light.raycast import offset_origins


@dataclass(frozen=True)
class SunPath:
    """The sun's samples over a window: times (T,) the UTC middles of the
    steps, direction (T, 3) unit vectors towards the sun in the scene's grid,
    altitude (T,) degrees, step_hours the length of one sample,
    min_altitude the altitude (deg) the sun must be above to count."""

    times: tuple[dt.datetime, ...]
    direction: np.ndarray
    altitude: np.ndarray
    step_hours: float
    min_altitude: float = 0.0

    @property
    def up(self) -> np.ndarray:
        """(T,) bool: the sun above min_altitude."""
        return self.altitude > self.min_altitude

    @property
    def day_hours(self) -> float:
        """Hours the sun is above min_altitude in the window (what an unobstructed point facing it gets)."""
        return float(np.count_nonzero(self.up)) * self.step_hours


def sun_path(start: dt.datetime, end: dt.datetime, step: dt.timedelta, latitude: float, longitude: float,
             convergence_deg: float = 0.0, min_altitude: float = 0.0) -> SunPath:
    """The sun at the middle of each step from start to end (aware datetimes):
    floor((end - start) / step) steps (the command asks for a whole number)."""
    from skypoint.sky.clock import sun_directions

    n = int((end - start) / step)
    times = tuple(start.astimezone(dt.timezone.utc) + (k + 0.5) * step for k in range(n))
    direction, altitude = sun_directions(times, latitude, longitude, convergence_deg)
    return SunPath(times, direction.reshape(-1, 3), altitude, step.total_seconds() / 3600.0, float(min_altitude))


@dataclass(frozen=True)
class SunHoursStats:
    """rays: how many were cast; points: how many points; samples: sun samples above min_altitude."""

    rays: int
    points: int
    samples: int

    @property
    def rays_per_point(self) -> float:
        return self.rays / max(self.points, 1)


def sunlight_hours(rays, positions: np.ndarray, normals: np.ndarray, path: SunPath,
                   coarse: int | None = None,
                   chunk_points: int = defaults.SUNHOURS.chunk_points,
                   progress: Callable[[int, int], None] | None = None,
                   fused: bool = True) -> tuple[np.ndarray, SunHoursStats]:
    """(N,) float32 hours of direct sun of each point (positions (N, 3) and unit
    normals (N, 3) in the scene's local frame) over `path`, with shadows from
    `rays` (skypoint.light.rays.ray_caster); and what it cost. coarse: samples
    between grid rays (default: defaults.SUNHOURS.grid_minutes of them, grid_samples_for).
    fused: with the embree engine, the whole count in one compiled loop over
    its packets (_fused); False, or the open3d engine: ray buffers and numpy
    (_chunk_counts). Both cast the same rays and give the same counts."""
    coarse = grid_samples_for(path.step_hours * 60.0) if coarse is None else int(coarse)
    if coarse < 1:
        raise ValueError(f"coarse must be >= 1 sample, got {coarse}")
    positions = np.asarray(positions, np.float32).reshape(-1, 3)
    normals = np.asarray(normals, np.float32).reshape(-1, 3)
    n = len(positions)
    hours = np.zeros(n, np.float32)
    up = np.ascontiguousarray(path.up)
    cast = 0
    if n and up.any():
        dirs = np.ascontiguousarray(path.direction, np.float64)
        packets = getattr(rays, "packets", None) if fused else None
        for a in range(0, n, chunk_points):
            b = min(n, a + chunk_points)
            if packets is not None:
                count, c = _fused_counts(packets, offset_origins(positions[a:b], normals[a:b]), normals[a:b], dirs,
                                         up, int(coarse))
            else:
                count, c = _chunk_counts(rays, positions[a:b], normals[a:b], dirs, up, int(coarse))
            hours[a:b] = count * np.float32(path.step_hours)
            cast += c
            if progress is not None:
                progress(b, n)
    return hours, SunHoursStats(cast, n, int(np.count_nonzero(up)))


def grid_samples_for(step_minutes: float, grid_minutes: float = defaults.SUNHOURS.grid_minutes) -> int:
    """Samples between a point's grid rays: grid_minutes of steps, at least 1."""
    return max(1, int(round(grid_minutes / step_minutes)))


def grid_samples(up: np.ndarray, coarse: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples every point is looked at first: each run of the sun above
    min_altitude, its first and last sample and every k % coarse == 0 between.
    Returns (E,) int32 sample indices in time order and (E,) bool marking each
    run's last one."""
    up = np.asarray(up, bool)
    edge = np.diff(np.concatenate([[False], up, [False]]).astype(np.int8))
    starts, ends = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1) - 1
    ks, last = [], []
    for a, b in zip(starts, ends):
        run = np.unique(np.concatenate([[a], np.arange(-(-a // coarse) * coarse, b + 1, coarse), [b]]))
        ks.append(run)
        last.append(np.arange(len(run)) == len(run) - 1)
    if not ks:
        return np.zeros(0, np.int32), np.zeros(0, bool)
    return np.concatenate(ks).astype(np.int32), np.concatenate(last)


def _chunk_counts(rays, positions: np.ndarray, normals: np.ndarray, dirs: np.ndarray, up: np.ndarray,
                  coarse: int) -> tuple[np.ndarray, int]:
    """Sunlit samples of each point of one chunk, and the rays cast."""
    n = len(positions)
    grid, last = grid_samples(up, coarse)
    origins = offset_origins(positions, normals)
    # every point at every grid sample: a ray where it faces the sun
    facing = normals @ dirs[grid].T.astype(np.float32) > 0.0
    p, e = np.nonzero(facing)
    lit = np.zeros((n, len(grid)), np.int8)
    lit[p, e] = _trace(rays, origins, dirs, p.astype(np.int32), grid[e])
    cast = len(p)
    del facing, p, e
    # a run's last grid sample counts for itself; every other starts an interval to the next
    count = lit[:, last].sum(axis=1, dtype=np.int64).astype(np.float64)
    j = np.flatnonzero(~last)
    span = (grid[j + 1] - grid[j]).astype(np.int64)
    la, lb = lit[:, j], lit[:, j + 1]
    count += (np.where(la == lb, la, 0).astype(np.int64) * span).sum(axis=1)
    # intervals whose ends disagree: bisected down to one sample
    p, jj = np.nonzero(la != lb)
    ua, ub = la[p, jj], lb[p, jj]
    del la, lb, lit
    p = p.astype(np.int32)
    ka, kb = grid[j[jj]], grid[j[jj] + 1]
    while len(p):
        same = ua == ub
        span = kb - ka
        done = same | (span <= 1)
        # an interval whose ends agree is taken as all lit or all dark; one sample long, its start decides
        count += np.bincount(p[done], weights=np.where(same[done], span[done], 1) * ua[done], minlength=n)
        keep = ~done
        p, ka, kb, ua, ub = p[keep], ka[keep], kb[keep], ua[keep], ub[keep]
        if not len(p):
            break
        km = (ka + kb) // 2
        um = np.zeros(len(p), np.int8)
        f = np.flatnonzero(_faces(normals, dirs, p, km))
        um[f] = _trace(rays, origins, dirs, p[f], km[f])
        cast += len(f)
        p = np.concatenate([p, p])
        ka, kb = np.concatenate([ka, km]), np.concatenate([km, kb])
        ua, ub = np.concatenate([ua, um]), np.concatenate([um, ub])
    return np.rint(count).astype(np.int64), cast


def _trace(rays, origins: np.ndarray, dirs: np.ndarray, point: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(M,) int8 1 where the ray from origins[point] towards dirs[k] is unoccluded."""
    buf = rays.buffer(len(point))
    _write_rays(origins, dirs, point, k, buf)
    return (~rays.occluded(buf)).view(np.int8)


@numba.njit(parallel=True, cache=True)
def _write_rays(origins, dirs, point, k, out):
    for i in numba.prange(len(point)):
        p, t = point[i], k[i]
        out[i, 0], out[i, 1], out[i, 2] = origins[p, 0], origins[p, 1], origins[p, 2]
        out[i, 3], out[i, 4], out[i, 5] = dirs[t, 0], dirs[t, 1], dirs[t, 2]


@numba.njit(parallel=True, cache=True)
def _faces(normals, dirs, point, k):
    """(M,) bool: does normals[point] face dirs[k] (n . s > 0)?"""
    out = np.empty(len(point), np.bool_)
    for i in numba.prange(len(point)):
        p, t = point[i], k[i]
        out[i] = normals[p, 0] * dirs[t, 0] + normals[p, 1] * dirs[t, 1] + normals[p, 2] * dirs[t, 2] > 0.0
    return out


def plain_sunlight_hours(rays, positions: np.ndarray, normals: np.ndarray, path: SunPath) -> np.ndarray:
    """(N,) float32 hours by one ray at every sample where the point faces the
    sun above min_altitude (the reference the sampled count is measured against)."""
    positions = np.asarray(positions, np.float32).reshape(-1, 3)
    normals = np.asarray(normals, np.float32).reshape(-1, 3)
    origins = offset_origins(positions, normals)
    count = np.zeros(len(positions), np.float32)
    for k in np.flatnonzero(path.up):
        d = path.direction[k]
        count += rays.sun(origins, d, normals.astype(np.float64) @ d > 0.0)
    return count * np.float32(path.step_hours)


# --- the fused Embree loop --------------------------------------------------------------------------------------

#: Points per task of the fused loop: their grid rays go out time by time in packets of 16 (one
#: direction, neighbouring points), and their bisections in rounds.
TASK_POINTS = 64


def _fused_counts(scene, origins: np.ndarray, normals: np.ndarray, dirs: np.ndarray, up: np.ndarray,
                  coarse: int) -> tuple[np.ndarray, int]:
    """_chunk_counts' answer in one compiled loop over Embree's packets (no ray buffers)."""
    grid, last = grid_samples(up, coarse)
    n = len(origins)
    count = np.zeros(n, np.int64)
    tasks = (n + TASK_POINTS - 1) // TASK_POINTS
    cast = np.zeros(tasks, np.int64)
    if len(grid):
        _fused(scene.occluded16, int(scene.scene), origins, normals, dirs, grid, last, count, cast)
    return count, int(cast.sum())


@numba.njit(parallel=True, cache=True)
def _fused(occluded16, scene, origins, normals, dirs, grid, last, count, cast):
    n, e_n = len(origins), len(grid)
    tasks = (n + TASK_POINTS - 1) // TASK_POINTS
    for task in numba.prange(tasks):
        a = task * TASK_POINTS
        m = min(n, a + TASK_POINTS) - a
        pk, valid = new_packet()
        lane_i = np.empty(PACKET, np.int64)
        lane_e = np.empty(PACKET, np.int64)
        lit = np.zeros((m, e_n), np.int8)
        rays = 0
        k = 0
        # 1. every point at every grid time it faces, time by time: a packet is one direction
        for e in range(e_n):
            t = grid[e]
            dx, dy, dz = dirs[t, 0], dirs[t, 1], dirs[t, 2]
            for q in range(m):
                p = a + q
                if normals[p, 0] * dx + normals[p, 1] * dy + normals[p, 2] * dz > 0.0:
                    set_ray(pk, k, origins[p, 0], origins[p, 1], origins[p, 2], dx, dy, dz)
                    lane_i[k], lane_e[k] = q, e
                    k += 1
                    if k == PACKET:
                        trace_packet(occluded16, scene, pk, valid, k)
                        for j in range(k):
                            lit[lane_i[j], lane_e[j]] = 1 if lane_visible(pk, j) else 0
                        rays += k
                        k = 0
        if k:
            trace_packet(occluded16, scene, pk, valid, k)
            for j in range(k):
                lit[lane_i[j], lane_e[j]] = 1 if lane_visible(pk, j) else 0
            rays += k
            k = 0
        # 2. agreeing neighbours count whole; disagreeing ones wait for bisection
        cap = m * e_n
        pq = np.empty(cap, np.int64)
        ka = np.empty(cap, np.int64)
        kb = np.empty(cap, np.int64)
        ua = np.empty(cap, np.int8)
        ub = np.empty(cap, np.int8)
        um = np.empty(cap, np.int8)
        pend = 0
        for q in range(m):
            c = 0
            for e in range(e_n):
                if last[e]:
                    c += lit[q, e]
                elif lit[q, e] == lit[q, e + 1]:
                    c += lit[q, e] * (grid[e + 1] - grid[e])
                elif grid[e + 1] - grid[e] == 1:
                    c += lit[q, e]
                else:
                    pq[pend], ka[pend], kb[pend], ua[pend], ub[pend] = q, grid[e], grid[e + 1], lit[q, e], \
                        lit[q, e + 1]
                    pend += 1
            count[a + q] += c
        # 3. bisection rounds: the mid agrees with one end, so each interval leaves one half to go on with
        while pend:
            for i in range(pend):
                km = (ka[i] + kb[i]) // 2
                p = a + pq[i]
                dx, dy, dz = dirs[km, 0], dirs[km, 1], dirs[km, 2]
                um[i] = 0
                if normals[p, 0] * dx + normals[p, 1] * dy + normals[p, 2] * dz > 0.0:
                    set_ray(pk, k, origins[p, 0], origins[p, 1], origins[p, 2], dx, dy, dz)
                    lane_i[k] = i
                    k += 1
                if k == PACKET or (i == pend - 1 and k):
                    trace_packet(occluded16, scene, pk, valid, k)
                    for j in range(k):
                        um[lane_i[j]] = 1 if lane_visible(pk, j) else 0
                    rays += k
                    k = 0
            keep = 0
            for i in range(pend):
                km = (ka[i] + kb[i]) // 2
                q = pq[i]
                if um[i] == ua[i]:          # [ka, km] all ua; go on with [km, kb]
                    count[a + q] += ua[i] * (km - ka[i])
                    ka[i], ua[i] = km, um[i]
                else:                       # [km, kb] all ub; go on with [ka, km]
                    count[a + q] += ub[i] * (kb[i] - km)
                    kb[i], ub[i] = km, um[i]
                if kb[i] - ka[i] == 1:      # one sample: its start decides
                    count[a + q] += ua[i]
                else:
                    pq[keep], ka[keep], kb[keep], ua[keep], ub[keep] = q, ka[i], kb[i], ua[i], ub[i]
                    keep += 1
            pend = keep
        cast[task] = rays
