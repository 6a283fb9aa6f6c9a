"""The relight kernel: stored sky-cell visibility + normals + albedo + a sky
+ the sun's shadow -> sky_lux, sun_lux, rgb, in memory, one chunk at a time
(docs/relight.md#kernel). `relight` (the database stage), live relighting in
play and the interreflection relight call it.

E_sky = max(0, n . sum_c f_c v_c): f_c the stored visible fraction of cell
c, v_c its illuminance vector under the sky (sky_basis.cell_vectors). The
sum is linear in the stored bytes, so a sky becomes a table of
bytes_per_point x 256 partial sums (relight_table) and a point costs one
lookup per stored byte. E_sun = DNI * max(0, n . s) * lit, lit the sun ray's
answer (sky_visibility.sun_visible). rgb = albedo * (E_sky * sky colour +
E_sun * sun colour) / pi, as a direct colouring writes it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.sky_basis import SkyBasis, cell_vectors, relight_table


@dataclass(frozen=True)
class SkyLight:
    """A sky prepared for relighting on one basis (built once per sky: sky_light).

    table: (bytes_per_point, 256, 4) float32 partial sums of cell illuminance vectors (lux).
    sky_colour: (3,) float32 linear RGB, luminance 1.
    sun_direction: (3,) float32 unit; sun_dni: lux (0: no sun); sun_colour: (3,) float32.
    """

    table: np.ndarray
    sky_colour: np.ndarray
    sun_direction: np.ndarray
    sun_dni: float
    sun_colour: np.ndarray


def sky_light(sky, basis: SkyBasis) -> SkyLight:
    """The SkyLight of a skypoint.sky Sky on `basis`."""
    sun = sky.sun if sky.sun is not None and sky.sun.direct_normal_illuminance > 0 else None
    return SkyLight(table=relight_table(cell_vectors(sky, basis), basis),
                    sky_colour=np.asarray(sky.sky_colour, np.float32),
                    sun_direction=np.zeros(3, np.float32) if sun is None else np.asarray(sun.direction, np.float32),
                    sun_dni=0.0 if sun is None else float(sun.direct_normal_illuminance),
                    sun_colour=np.zeros(3, np.float32) if sun is None else np.asarray(sun.colour, np.float32))


#: Points per task of the parallel loop (a compile-time global): a task sums
#: one stored byte's table row (256 x 16 B, in L1) into all its points'
#: accumulators before the next byte, so the table is read row by row.
TASK_POINTS = defaults.RELIGHT.task_points


@numba.njit(parallel=True, cache=True, fastmath=True)
def _relight(vis, normals, albedo, table, sky_colour, sun_dir, sun_dni, sun_colour, lit, sky_lux, sun_lux, rgb):
    n, nb = vis.shape
    inv_pi = np.float32(1.0 / np.pi)
    for t in numba.prange((n + TASK_POINTS - 1) // TASK_POINTS):
        first = t * TASK_POINTS
        m = min(n, first + TASK_POINTS) - first
        ax = np.zeros(TASK_POINTS, np.float32)
        ay = np.zeros(TASK_POINTS, np.float32)
        az = np.zeros(TASK_POINTS, np.float32)
        for j in range(nb):
            for q in range(m):
                b = vis[first + q, j]
                ax[q] += table[j, b, 0]
                ay[q] += table[j, b, 1]
                az[q] += table[j, b, 2]
        for q in range(m):
            p = first + q
            nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
            e = max(np.float32(0.0), nx * ax[q] + ny * ay[q] + nz * az[q])
            s = np.float32(0.0)
            if lit[p] != 0:
                s = np.float32(sun_dni) * max(np.float32(0.0), nx * sun_dir[0] + ny * sun_dir[1] + nz * sun_dir[2])
            sky_lux[p] = e
            sun_lux[p] = s
            for k in range(3):
                rgb[p, k] = albedo[p, k] * (e * sky_colour[k] + s * sun_colour[k]) * inv_pi


def relight_points(vis: np.ndarray, normals: np.ndarray, albedo: np.ndarray, light: SkyLight,
                   lit: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sky_lux (N,), sun_lux (N,), rgb (N, 3)) float32 of N points from their
    stored visibility vis (N, bytes_per_point) uint8, unit normals (N, 3),
    linear albedo (N, 3) and sun mask lit (N,) (nonzero: the sun reaches the
    point; None: no sun)."""
    n = len(vis)
    if vis.ndim != 2 or vis.shape[1] != light.table.shape[0]:
        raise ValueError(f"visibility is {vis.shape}, the sky light's basis stores {light.table.shape[0]} bytes a point")
    sky_lux = np.empty(n, np.float32)
    sun_lux = np.empty(n, np.float32)
    rgb = np.empty((n, 3), np.float32)
    if lit is None or light.sun_dni <= 0:
        lit = np.zeros(n, np.uint8)
    _relight(np.ascontiguousarray(vis, np.uint8), np.ascontiguousarray(normals, np.float32),
             np.ascontiguousarray(albedo, np.float32), light.table, light.sky_colour, light.sun_direction,
             np.float32(light.sun_dni), light.sun_colour, np.ascontiguousarray(lit, np.uint8), sky_lux, sun_lux, rgb)
    return sky_lux, sun_lux, rgb
