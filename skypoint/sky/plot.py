"""Sky-dome plot: fisheye luminance false colour with the element boundaries
drawn over it (as the paper's Fig. 3) and the sun marked. matplotlib, Agg.

Projection: equidistant (radius proportional to the zenith angle), plan view
as in a sun-path diagram: north up, east right, horizon on the outer circle.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from skypoint.sky.model import Sky
from skypoint.sky.types import SkyElements, direction_from_angles


def _xy(zenith: np.ndarray, azimuth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(zenith) / (np.pi / 2)
    return r * np.sin(azimuth), r * np.cos(azimuth)


def _outline(b: np.ndarray, step: float = np.radians(2.0)) -> np.ndarray:
    """Polyline (m, 2) round one cell [Z0, Z1, A0, A1] in plot coordinates."""
    z0, z1, a0, a1 = b
    n_a = max(2, int(np.ceil((a1 - a0) / step)) + 1)
    arc = np.linspace(a0, a1, n_a)
    z = np.concatenate([np.full(n_a, z0), np.full(n_a, z1)[::-1], [z0]])
    a = np.concatenate([arc, arc[::-1], [a0]])
    return np.stack(_xy(z, a), axis=1)


def plot_sky(sky: Sky, elements: SkyElements, out: str | Path, resolution: int = 600) -> Path:
    """Write the sky-dome PNG to `out` and return its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm

    u = np.linspace(-1.0, 1.0, resolution)
    x, y = np.meshgrid(u, u)
    r = np.hypot(x, y)
    inside = r <= 1.0
    dirs = direction_from_angles(np.clip(r, 0, 1) * np.pi / 2, np.arctan2(x, y))
    lum = np.full(r.shape, np.nan)
    lum[inside] = sky.luminance(dirs[inside])

    fig, ax = plt.subplots(figsize=(7.2, 6.4), dpi=110)
    finite = lum[np.isfinite(lum)]
    lo, hi = float(finite.min()), float(finite.max())
    norm = LogNorm(vmin=lo, vmax=hi * 1.0001) if hi > lo * 1.01 else None
    img = ax.imshow(lum, origin="lower", extent=(-1, 1, -1, 1), cmap="inferno", norm=norm,
                    interpolation="bilinear")
    cbar = fig.colorbar(img, ax=ax, shrink=0.85)
    cbar.set_label("sky luminance (cd/m²)")

    lines = [_outline(b) for b in elements.bounds]
    ax.add_collection(LineCollection(lines, colors="cyan", linewidths=0.45, alpha=0.8))
    ex, ey = _xy(np.arccos(np.clip(elements.directions[:, 2], -1, 1)),
                 np.arctan2(elements.directions[:, 0], elements.directions[:, 1]))
    ax.plot(ex, ey, ".", color="white", markersize=1.5)

    if sky.sun is not None and sky.sun.altitude_deg > 0:
        sx, sy = _xy(np.radians(90 - sky.sun.altitude_deg), np.radians(sky.sun.azimuth_deg))
        ax.plot(sx, sy, marker="o", markersize=12, markerfacecolor="none", markeredgecolor="yellow",
                markeredgewidth=2)
        ax.annotate(f"sun {sky.sun.altitude_deg:.1f}°, {sky.sun.azimuth_deg:.1f}°", (sx, sy),
                    xytext=(14, 14), textcoords="offset points", color="yellow", fontsize=8,
                    bbox={"boxstyle": "round", "facecolor": "black", "alpha": 0.6, "linewidth": 0})

    ring = np.linspace(0, 2 * np.pi, 361)
    for alt in (0, 30, 60):
        rr = (90 - alt) / 90
        ax.plot(rr * np.sin(ring), rr * np.cos(ring), color="grey", linewidth=0.6)
    for label, (tx, ty) in {"N": (0, 1.06), "E": (1.06, 0), "S": (0, -1.06), "W": (-1.06, 0)}.items():
        ax.text(tx, ty, label, ha="center", va="center", fontsize=11, weight="bold")

    eps = elements.epsilon
    eps_text = "" if not np.isfinite(eps) else f", ε = {eps:.4g} cd/m²·sr"
    ax.set_title(f"CIE sky type {sky.type}: {len(elements)} elements ({elements.method}{eps_text})\n"
                 f"Lz = {sky.zenith_luminance:.4g} cd/m², sky Eh = {sky.horizontal_illuminance:.5g} lx"
                 " — plan view, north up", fontsize=9)
    ax.set_xlim(-1.15, 1.15)
    ax.set_ylim(-1.15, 1.15)
    ax.set_aspect("equal")
    ax.axis("off")
    out = Path(out)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
