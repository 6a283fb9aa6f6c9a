"""Sky hemisphere -> sky elements (paper §3.1), adaptive or fixed.

Adaptive: the cell of largest energy I = integral of L dw (cd/m^2 sr; L dw,
not L cos Z dw, so the bright sky near the horizon that lights facades is
not left coarse) is cut, 2 x 2 or 2 along a long side, until every element's
energy is <= epsilon, or defaults.SKY.circumsolar_tightening times less in the
aureole; a target count stops at the count nearest N. Each element stores,
from Gauss quadrature over the cell, its solid angle, direction (the
normalised illuminance vector v = integral of L w dw) and luminance |v| / dw,
so n . v is the exact illuminance on a plane that sees the whole element.
See docs/sky.md#elements.
"""
from __future__ import annotations

import heapq
import re

import numpy as np

from skypoint import defaults
from skypoint.sky.quadrature import CellIntegrals, cell_integrals
from skypoint.sky.types import SkyElements, direction_from_angles

HALF_PI = np.pi / 2
TWO_PI = 2 * np.pi

#: Tregenza's 145 patches: altitude bands of 12 deg and the patches per band.
TREGENZA_COUNTS = (30, 30, 24, 24, 18, 12, 6)


def _children(b: np.ndarray) -> np.ndarray:
    """Split one cell [Z0, Z1, A0, A1] into 2 or 4 children (k, 4)."""
    z0, z1, a0, a1 = b
    z_mid = np.arccos(0.5 * (np.cos(z0) + np.cos(z1)))
    a_mid = 0.5 * (a0 + a1)
    height = z1 - z0
    width = (a1 - a0) * np.sin(0.5 * (z0 + z1))
    if width > 2.0 * height:
        return np.array([[z0, z1, a0, a_mid], [z0, z1, a_mid, a1]])
    if height > 2.0 * width:
        return np.array([[z0, z_mid, a0, a1], [z_mid, z1, a0, a1]])
    return np.array([[z0, z_mid, a0, a_mid], [z0, z_mid, a_mid, a1],
                     [z_mid, z1, a0, a_mid], [z_mid, z1, a_mid, a1]])


class _Tree:
    """Leaf cells of the adaptive split with their integrals, split largest first."""

    def __init__(self, luminance, nodes: int, start: np.ndarray, weight=None):
        self.luminance, self.nodes = luminance, nodes
        self.weight = (lambda b: np.ones(b.shape[0])) if weight is None else weight
        self.bounds: list[np.ndarray] = []
        self.parts: list[CellIntegrals] = []
        self.alive: list[bool] = []
        self.heap: list[tuple[float, int]] = []
        self.count = 0
        self._add(start)

    def _add(self, bounds: np.ndarray) -> None:
        ints = cell_integrals(self.luminance, bounds, self.nodes)
        priority = ints.energy * self.weight(bounds)
        for k in range(bounds.shape[0]):
            idx = len(self.bounds)
            self.bounds.append(bounds[k])
            self.parts.append(CellIntegrals(ints.solid_angle[k], ints.energy[k], ints.vector[k]))
            self.alive.append(True)
            heapq.heappush(self.heap, (-float(priority[k]), idx))
        self.count += bounds.shape[0]

    def top(self) -> tuple[float, int]:
        energy, idx = self.heap[0]
        return -energy, idx

    def split_top(self) -> None:
        _, idx = heapq.heappop(self.heap)
        self.alive[idx] = False
        self.count -= 1
        self._add(_children(self.bounds[idx]))

    def next_gain(self) -> int:
        """How many elements splitting the top cell adds (1 or 3)."""
        return _children(self.bounds[self.top()[1]]).shape[0] - 1

    def leaves(self) -> tuple[np.ndarray, CellIntegrals]:
        keep = [i for i, a in enumerate(self.alive) if a]
        keep.sort(key=lambda i: tuple(self.bounds[i]))
        return (np.array([self.bounds[i] for i in keep]),
                CellIntegrals(np.array([self.parts[i].solid_angle for i in keep]),
                              np.array([self.parts[i].energy for i in keep]),
                              np.array([self.parts[i].vector for i in keep])))


def sun_distance(bounds: np.ndarray, sun_direction: np.ndarray) -> np.ndarray:
    """Angle (rad, (k,)) from the sun to the point of each cell nearest to it in
    zenith and azimuth (0 for the cell holding the sun)."""
    zs = np.arccos(np.clip(sun_direction[2], -1.0, 1.0))
    az_s = np.arctan2(sun_direction[0], sun_direction[1]) % TWO_PI
    z = np.clip(zs, bounds[:, 0], bounds[:, 1])
    mid = 0.5 * (bounds[:, 2] + bounds[:, 3])
    rel = (az_s - mid + np.pi) % TWO_PI - np.pi          # sun azimuth relative to the cell's middle
    half = 0.5 * (bounds[:, 3] - bounds[:, 2])
    a = mid + np.clip(rel, -half, half)
    nearest = direction_from_angles(z, a)
    return np.arccos(np.clip(nearest @ sun_direction, -1.0, 1.0))


def circumsolar_weight(sun_direction: np.ndarray | None):
    """Split-priority weight: defaults.SKY.circumsolar_tightening for cells reaching
    within defaults.SKY.circumsolar_deg of the sun, else 1 (None: no sun, all 1)."""
    if sun_direction is None:
        return None
    radius = np.radians(defaults.SKY.circumsolar_deg)
    factor = defaults.SKY.circumsolar_tightening

    def weight(bounds: np.ndarray) -> np.ndarray:
        return np.where(sun_distance(bounds, sun_direction) < radius, factor, 1.0)
    return weight


def adaptive_cells(luminance, *, elements: int | None = None, epsilon: float | None = None,
                   sun_direction: np.ndarray | None = None,
                   nodes: int = defaults.SKY.cell_gauss_nodes,
                   max_elements: int = defaults.SKY.max_elements) -> tuple[np.ndarray, CellIntegrals, float]:
    """Leaf bounds (n, 4), their integrals and the epsilon met (the largest
    remaining weighted energy when a count was asked). Exactly one of
    elements / epsilon. A sun_direction tightens the split around the sun."""
    start = np.array([[0.0, HALF_PI, 0.0, TWO_PI]])
    tree = _Tree(luminance, nodes, start, circumsolar_weight(sun_direction))
    if epsilon is not None:
        total = float(tree.parts[0].energy)  # the whole hemisphere; each element holds <= epsilon
        if total / epsilon > max_elements:
            raise ValueError(f"epsilon {epsilon:g} would need more than {max_elements} elements "
                             f"(the sky's energy is {total:.4g} cd/m^2 sr)")
        while tree.top()[0] > epsilon:
            if tree.count + tree.next_gain() > max_elements:
                raise ValueError(f"epsilon {epsilon:g} would need more than {max_elements} elements")
            tree.split_top()
    else:
        while tree.count < elements:
            after = tree.count + tree.next_gain()
            if after > elements and after - elements > elements - tree.count:
                break
            tree.split_top()
        epsilon = tree.top()[0]
    bounds, ints = tree.leaves()
    return bounds, ints, float(epsilon)


def tregenza_bounds(subdivision: int = 1) -> np.ndarray:
    """Reinhart MF:subdivision patches (Tregenza for 1): (144 m^2 + 1, 4) bounds.

    Bands of 90/(7m + 0.5) deg altitude with m x Tregenza's counts, the first
    patch of each band centred on north (azimuth bounds wrap past 2 pi there),
    and a polar cap of half a band's height.
    """
    m = int(subdivision)
    band = np.radians(90.0 / (7 * m + 0.5))
    rows = []
    for r in range(7 * m):
        count = TREGENZA_COUNTS[r // m] * m
        z_hi, z_lo = HALF_PI - r * band, HALF_PI - (r + 1) * band
        width = TWO_PI / count
        for k in range(count):
            a0 = (k * width - 0.5 * width) % TWO_PI
            rows.append([z_lo, z_hi, a0, a0 + width])
    rows.append([0.0, HALF_PI - 7 * m * band, 0.0, TWO_PI])
    return np.array(rows)


def parse_method(method: str) -> tuple[str, int]:
    """("adaptive"|"tregenza"|"reinhart", subdivision) from a method name."""
    if method in ("adaptive", "tregenza"):
        return method, 1
    match = re.fullmatch(r"reinhart:([1-9][0-9]*)", method)
    if match:
        return "reinhart", int(match.group(1))
    raise ValueError(f"unknown sky split method '{method}'; valid: adaptive, tregenza, reinhart:N (N >= 1)")


def elements_from_cells(bounds: np.ndarray, ints: CellIntegrals, colour_of, epsilon: float,
                        method: str) -> SkyElements:
    """SkyElements from cell bounds (n, 4) and their integrals."""
    norm = np.linalg.norm(ints.vector, axis=1)
    safe = np.where(norm > 0.0, norm, 1.0)
    centre = _centres(bounds)
    directions = np.where(norm[:, None] > 0.0, ints.vector / safe[:, None], centre)
    return SkyElements(directions=directions, solid_angle=ints.solid_angle,
                       luminance=norm / ints.solid_angle, bounds=bounds,
                       colour=colour_of(directions), epsilon=float(epsilon), method=method,
                       mean_luminance=ints.energy / ints.solid_angle)


def _centres(bounds: np.ndarray) -> np.ndarray:
    """Directions (n, 3) at the (cos Z, azimuth) centre of each cell."""
    mu = 0.5 * (np.cos(bounds[:, 0]) + np.cos(bounds[:, 1]))
    return direction_from_angles(np.arccos(mu), 0.5 * (bounds[:, 2] + bounds[:, 3]))
