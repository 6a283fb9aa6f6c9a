"""A fixed basis of the sky for relighting: the upper hemisphere cut into
equal-solid-angle cells, independent of any sky (docs/relight.md#basis).

Cells lie in zenith rings (zones) from the zenith down to the horizon, each
ring split evenly in azimuth; ring boundaries are placed so that every cell
has exactly 2*pi / cells sr, and the rings' cell counts follow the ideal
(square-ish cells) by cumulative rounding, the equal-area zonal partition of
Leopardi (2006) restricted to a hemisphere. A point stores, per cell, the
fraction of a few jittered rays that reach the sky (skypoint/light/sky_visibility.py);
a sky then becomes one illuminance vector per cell (cell_vectors), and a
relight is a sum of those vectors weighted by the stored fractions
(skypoint/light/relight_kernel.py).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

#: The name of the partition in the database's meta (sky_basis), and its version:
#: a change of the cells' layout or of the sampling pattern bumps it.
SCHEME = "equal-area-zones"
VERSION = 1
#: Bits a cell's fraction may be stored in (a byte holds 8 / bits cells).
BITS = (1, 2, 4, 8)
#: Gauss-Legendre nodes per axis of a cell's luminance integral: the cells
#: are a few degrees across, where the CIE gradation and indicatrix are smooth
#: away from the sun; more nodes serve the circumsolar cell.
GAUSS_NODES = 8


@dataclass(frozen=True)
class SkyBasis:
    """Equal-solid-angle cells of the upper hemisphere.

    cells: how many; bits: bits a cell's stored fraction takes (a level 0..samples = 2^bits - 1).
    rays: jittered rays per cell and point (>= samples; more are dithered down to the levels).
    bounds: (cells, 4) float64 [zenith_min, zenith_max, azimuth_min, azimuth_max] radians.
    rings: (R,) int64 cells per ring, zenith first.
    """

    cells: int
    bits: int
    rays: int
    bounds: np.ndarray
    rings: np.ndarray

    @property
    def samples(self) -> int:
        """The top stored level of a cell (fully visible): 2^bits - 1."""
        return (1 << self.bits) - 1

    @property
    def cells_per_byte(self) -> int:
        return 8 // self.bits

    @property
    def bytes_per_point(self) -> int:
        """Width of the stored uint8 column (the last byte may be partly empty)."""
        return -(-self.cells // self.cells_per_byte)

    @property
    def solid_angle(self) -> float:
        """sr of every cell."""
        return 2.0 * np.pi / self.cells

    @property
    def directions(self) -> np.ndarray:
        """(cells, 3) float64 unit centre directions (mid cos Z, mid azimuth)."""
        z0, z1, a0, a1 = (self.bounds[:, k] for k in range(4))
        mu = 0.5 * (np.cos(z0) + np.cos(z1))
        az = 0.5 * (a0 + a1)
        s = np.sqrt(np.clip(1.0 - mu * mu, 0.0, 1.0))
        return np.stack([s * np.sin(az), s * np.cos(az), mu], axis=1)

    def meta(self) -> dict:
        """The database's description of the basis (meta sky_basis, JSON)."""
        return {"scheme": SCHEME, "version": VERSION, "cells": int(self.cells), "bits": int(self.bits),
                "samples": int(self.samples), "rays": int(self.rays), "bytes_per_point": int(self.bytes_per_point), "column": COLUMN}

    def fingerprint(self) -> str:
        """12 hex digits of meta(): part of a relit colouring's key."""
        return hashlib.sha256(json.dumps(self.meta(), sort_keys=True).encode()).hexdigest()[:12]


#: The chunk column the visibility is stored in (uint8, bytes_per_point wide).
COLUMN = "sky_cells"


def sky_basis(cells: int, bits: int, rays: int | None = None) -> SkyBasis:
    """The equal-area zonal partition of the upper hemisphere into `cells`
    cells (>= 3), each stored in `bits` bits from `rays` rays per cell and
    point (None: 2^bits - 1, the count exactly). ValueError for other values."""
    cells, bits = int(cells), int(bits)
    rays = (1 << bits) - 1 if rays is None else int(rays)
    if not (1 << bits) - 1 <= rays <= 255:
        raise ValueError(f"rays per cell must be {(1 << bits) - 1} to 255 for {bits} bits, got {rays}")
    if cells < 3:
        raise ValueError(f"a sky basis needs at least 3 cells, got {cells}")
    if bits not in BITS:
        raise ValueError(f"bits per cell must be one of {', '.join(map(str, BITS))}, got {bits}")
    omega = 2.0 * np.pi / cells
    rings = max(1, int(round((np.pi / 2) / np.sqrt(omega))))
    zen = np.linspace(0.0, np.pi / 2, rings + 1)
    ideal = 2.0 * np.pi * (np.cos(zen[:-1]) - np.cos(zen[1:])) / omega      # sums to cells
    cum = np.round(np.cumsum(ideal)).astype(np.int64)
    cum[-1] = cells
    counts = np.diff(np.concatenate([[0], cum]))
    counts = counts[counts > 0]
    cum = np.cumsum(counts)
    # ring k ends where the cells so far fill their solid angle: cos Z = 1 - cum * omega / (2 pi)
    mu = np.clip(1.0 - np.concatenate([[0], cum]) * omega / (2.0 * np.pi), 0.0, 1.0)
    mu[-1] = 0.0
    bounds = []
    for k, m in enumerate(counts):
        z0, z1 = np.arccos(mu[k]), np.arccos(mu[k + 1])
        a = np.linspace(0.0, 2.0 * np.pi, int(m) + 1)
        bounds += [(z0, z1, a[j], a[j + 1]) for j in range(int(m))]
    return SkyBasis(cells, bits, rays, np.asarray(bounds, np.float64), counts.astype(np.int64))


def basis_from_meta(meta: dict) -> SkyBasis:
    """The SkyBasis a database's meta sky_basis describes; ValueError for an unknown scheme or version."""
    if meta.get("scheme") != SCHEME or meta.get("version") != VERSION:
        raise ValueError(f"sky basis {meta.get('scheme')!r} version {meta.get('version')!r} is not "
                         f"{SCHEME!r} version {VERSION}")
    return sky_basis(int(meta["cells"]), int(meta["bits"]), int(meta.get("rays", (1 << int(meta["bits"])) - 1)))


def cell_vectors(sky, basis: SkyBasis) -> np.ndarray:
    """(cells, 3) float64 illuminance vector of each cell under `sky` (lux):
    the integral of L(w) w dw over the cell, so n . v is the illuminance a
    plane of normal n receives from the whole cell. Computed once per sky."""
    from skypoint.sky.quadrature import cell_integrals

    return cell_integrals(sky.luminance, basis.bounds, GAUSS_NODES).vector


def relight_table(vectors: np.ndarray, basis: SkyBasis) -> np.ndarray:
    """(bytes_per_point, 256, 4) float32: entry [j, b] is the sum over the
    cells packed in byte j of (stored count / samples) * their vector, for
    every byte value b (the fourth lane pads to 16 bytes). The relight of a
    point is then one lookup per stored byte."""
    k, bits, s = basis.cells_per_byte, basis.bits, basis.samples
    v = np.zeros((basis.bytes_per_point * k, 3), np.float64)
    v[:basis.cells] = vectors
    v = v.reshape(basis.bytes_per_point, k, 3)
    values = np.arange(256)
    table = np.zeros((basis.bytes_per_point, 256, 4), np.float64)
    mask = (1 << bits) - 1
    for i in range(k):
        frac = ((values >> (i * bits)) & mask) / s          # (256,)
        table[:, :, :3] += frac[None, :, None] * v[:, i, None, :]
    return table.astype(np.float32)
