"""Gauss-Legendre integrals of a luminance function over zenith/azimuth cells.

A cell [Z0, Z1] x [A0, A1] is integrated in (mu = cos Z, A), where the solid
angle element is simply dmu dA, so a product rule with n x n nodes is exact
for polynomials of degree 2n-1 in each variable.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from skypoint.sky.types import direction_from_angles

#: A luminance function: unit directions (N, 3) -> cd/m^2 (N,).
LuminanceFunction = Callable[[np.ndarray], np.ndarray]


@lru_cache(maxsize=16)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on [0, 1] (n,)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


@dataclass(frozen=True)
class CellIntegrals:
    """Integrals over k cells.

    solid_angle: (k,) sr.
    energy: (k,) integral of L dw (cd/m^2 sr): the paper's I = L*dA.
    vector: (k, 3) integral of L*w dw, w the unit direction: the cell's
        "illuminance vector"; n . vector is the exact illuminance on any plane
        of normal n that sees the whole cell.
    """

    solid_angle: np.ndarray
    energy: np.ndarray
    vector: np.ndarray


def cell_integrals(luminance: LuminanceFunction, bounds: np.ndarray, n: int) -> CellIntegrals:
    """Integrate `luminance` over cells bounds (k, 4) = [Z0, Z1, A0, A1] (rad)."""
    bounds = np.asarray(bounds, dtype=np.float64).reshape(-1, 4)
    t, w = _gauss(n)
    mu_lo, mu_hi = np.cos(bounds[:, 1]), np.cos(bounds[:, 0])
    a_lo, a_hi = bounds[:, 2], bounds[:, 3]
    dmu, da = mu_hi - mu_lo, a_hi - a_lo
    mu = mu_lo[:, None, None] + dmu[:, None, None] * t[None, :, None]     # (k, n, 1)
    az = a_lo[:, None, None] + da[:, None, None] * t[None, None, :]        # (k, 1, n)
    mu, az = np.broadcast_arrays(mu, az)
    dirs = direction_from_angles(np.arccos(np.clip(mu, -1.0, 1.0)), az)   # (k, n, n, 3)
    lum = luminance(dirs.reshape(-1, 3)).reshape(mu.shape)
    weight = (w[:, None] * w[None, :])[None] * (dmu * da)[:, None, None]  # (k, n, n)
    lw = lum * weight
    return CellIntegrals(
        solid_angle=dmu * da,
        energy=lw.sum(axis=(1, 2)),
        vector=np.einsum("kij,kijc->kc", lw, dirs),
    )


def hemisphere_integrals(luminance: LuminanceFunction, sun_direction: np.ndarray | None,
                         n: int) -> CellIntegrals:
    """Integrals over the whole upper hemisphere (one cell).

    The domain is cut into four blocks meeting at the sun so the circumsolar
    cusp of f(chi) (|chi| is not smooth at the sun) lies on block corners,
    where Gauss-Legendre still converges fast.
    """
    if sun_direction is None or sun_direction[2] <= 0.0 or sun_direction[2] >= 1.0:
        zs, az_s = np.pi / 4, 0.0
    else:
        zs = float(np.arccos(sun_direction[2]))
        az_s = float(np.arctan2(sun_direction[0], sun_direction[1]) % (2 * np.pi))
    blocks = np.array([
        [0.0, zs, az_s, az_s + np.pi], [0.0, zs, az_s + np.pi, az_s + 2 * np.pi],
        [zs, np.pi / 2, az_s, az_s + np.pi], [zs, np.pi / 2, az_s + np.pi, az_s + 2 * np.pi],
    ])
    parts = cell_integrals(luminance, blocks, n)
    return CellIntegrals(
        solid_angle=np.array([parts.solid_angle.sum()]),
        energy=np.array([parts.energy.sum()]),
        vector=parts.vector.sum(axis=0, keepdims=True),
    )
