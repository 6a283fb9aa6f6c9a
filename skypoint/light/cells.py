"""Coarse sky cells for the LOD residual (our extension of paper §3.3).

The paper draws the residual R_p(j) of the dropped elements as unshadowed
ambient light. Dropped elements are the ones grazing the point's plane, and
in a street those are mostly hidden, so the ambient residual is too bright
and mu has to stay tiny (almost nothing is dropped). Here the sky is also cut
into a few coarse cells (altitude bands x azimuth sectors, LOD_CELL_* in
defaults); the dropped energy of each cell is weighted by one visibility ray
per (point, cell) towards a direction inside the cell. A point then costs j_p
+ (cells holding dropped energy) rays instead of every element.

The cell's directions are tabulated like the element strata
(skypoint/light/sampling.py): CELL_SAMPLES directions per cell, each one
inside an element of the cell picked with probability proportional to the
element's energy (systematic sampling), and a point takes one by its hash.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skypoint import defaults
from skypoint.sky.types import SkyElements


@dataclass(frozen=True)
class SkyCells:
    """A partition of the sky elements into C coarse cells.

    cell: (n,) int64 cell of each element (0 .. C-1).
    matrix: (C, n) float32 indicator, matrix[c, i] = 1 iff element i is in cell c.
    colour: (C, 3) float64 energy-weighted mean colour of each cell (luminance 1).
    table: (C, S, 3) float32 unit directions inside each cell, energy-sampled.
    """

    cell: np.ndarray
    matrix: np.ndarray
    colour: np.ndarray
    table: np.ndarray

    def __len__(self) -> int:
        return int(self.matrix.shape[0])


def sky_cells(elements: SkyElements, altitude_edges_deg=defaults.LOD_CELL_ALTITUDES_DEG,
              sectors=defaults.LOD_CELL_SECTORS, samples: int = defaults.ELEMENT_STRATA,
              seed: int = 2) -> SkyCells:
    """Cut the elements into altitude bands (edges in degrees, ascending, 0 .. 90)
    with sectors[k] azimuth sectors in band k, by each element's direction."""
    edges = np.asarray(altitude_edges_deg, np.float64)
    sectors = np.asarray(sectors, np.int64)
    if len(sectors) != len(edges) - 1:
        raise ValueError("need one sector count per altitude band")
    d = np.asarray(elements.directions, np.float64)
    alt = np.degrees(np.arcsin(np.clip(d[:, 2], -1.0, 1.0)))
    az = np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0
    band = np.clip(np.searchsorted(edges, alt, side="right") - 1, 0, len(sectors) - 1)
    first = np.concatenate([[0], np.cumsum(sectors)])
    raw = first[band] + np.minimum((az / 360.0 * sectors[band]).astype(np.int64), sectors[band] - 1)
    used, cell = np.unique(raw, return_inverse=True)         # drop empty cells
    n_cells = len(used)
    matrix = np.zeros((n_cells, len(d)), np.float32)
    matrix[cell, np.arange(len(d))] = 1.0
    energy = np.asarray(elements.energy, np.float64)
    colour = (matrix.astype(np.float64) * energy) @ np.asarray(elements.colour, np.float64)
    colour /= np.maximum(colour @ np.array([0.2126, 0.7152, 0.0722]), 1e-30)[:, None]
    rng = np.random.default_rng(seed)
    table = np.empty((n_cells, samples, 3), np.float32)
    for c in range(n_cells):
        members = np.flatnonzero(cell == c)
        cdf = np.cumsum(energy[members])
        # systematic sampling: one element per 1/samples of the cell's energy
        picks = members[np.minimum(np.searchsorted(cdf, (np.arange(samples) + rng.uniform()) / samples * cdf[-1]),
                                   len(members) - 1)]
        u, v = rng.uniform(size=(2, samples))
        dirs = elements.sample_directions(u[:, None], v[:, None])    # (samples, n, 3)
        table[c] = dirs[np.arange(samples), picks]
    return SkyCells(cell, matrix, colour, table)
