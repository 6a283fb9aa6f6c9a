"""The paper's test scene (§5): randomly placed boxes on a ground plane.

About 300,000 triangles by default, laid out in blocks between streets so a
street-level camera can fly along the main street: 30 frames at 512x512.
"""
from __future__ import annotations

import numpy as np

from skypoint.camera.path import make_path
from skypoint.constants import PAPER_ELEMENTS, PAPER_FRAMES, PAPER_RESOLUTION
from skypoint.samples.geometry import BOX_TRIANGLES, MeshBuilder, boxes, quad
from skypoint.samples.writer import Sample

BLOCK = 40.0      # block size (m)
STREET = 12.0     # street width (m)
BOXES_PER_BLOCK = 8

SKY_TOML = f"""# Clear sky (CIE type 12) with the sun in the south-east, as in the paper's
# daytime townscape. Lux values typical of a clear mid-latitude afternoon.
[sky]
type = 12
horizontal_illuminance = 15000.0

[sun]
altitude = 40.0
azimuth = 150.0
direct_normal_illuminance = 75000.0

[sampling]
elements = {PAPER_ELEMENTS}
"""


def boxes_sample(triangles: int = 300_000, seed: int = 0) -> Sample:
    """Random boxes (10 triangles each) on a ground plane tiled in one cell per
    block (2 triangles each): a city's terrain is a mesh too, and per-polygon
    LOD needs ground polygons of street size, not one quad under the city."""
    rng = np.random.default_rng(seed)
    pitch = BLOCK + STREET
    blocks_per_side = max(1, int(np.ceil(np.sqrt((triangles - 2) / BOX_TRIANGLES / BOXES_PER_BLOCK))))
    half = blocks_per_side * pitch / 2
    cells = blocks_per_side + 2  # one block of margin all round
    n = (triangles - 2 * cells * cells) // BOX_TRIANGLES
    if n < 1:
        raise ValueError(f"the boxes sample needs at least {2 * cells * cells + BOX_TRIANGLES} triangles")
    # block index of each box, its position inside the block
    b = rng.integers(0, blocks_per_side, size=(n, 2))
    size = rng.uniform(4.0, 16.0, size=(n, 2))
    off = rng.uniform(0.0, 1.0, size=(n, 2)) * (BLOCK - size)
    lo_xy = -half + STREET / 2 + b * pitch + off
    height = rng.gamma(2.0, 6.0, size=n) + 3.0
    lo = np.column_stack([lo_xy, np.zeros(n)])
    hi = np.column_stack([lo_xy + size, height])
    mb = MeshBuilder()
    grey = rng.uniform(0.25, 0.6, size=n)
    g = mb.material("ground", (0.2, 0.2, 0.2))
    edges = np.linspace(-half - pitch, half + pitch, cells + 1)
    for x0, x1 in zip(edges[:-1], edges[1:]):
        for y0, y1 in zip(edges[:-1], edges[1:]):
            mb.add(*quad(x0, y0, x1, y1), g)
    # four facade greys as materials keep the MTL short
    levels = np.array([0.3, 0.4, 0.5, 0.6])
    for i, lv in enumerate(levels):
        mb.material(f"box{i}", (lv, lv, lv * 0.95))
    mat = 1 + np.argmin(np.abs(grey[:, None] - levels[None]), axis=1)
    v, t = boxes(lo, hi)
    mb.add(v, t, np.repeat(mat, BOX_TRIANGLES))
    scene = mb.build("boxes")
    # camera: along the street x = 0 (between block columns), eye 1.6 m, 30 frames
    street_x = -half + blocks_per_side // 2 * pitch  # centre line of a street between block columns
    frames = PAPER_FRAMES
    ys = np.linspace(-60.0, 0.0, frames)
    eyes = np.column_stack([np.full(frames, street_x), ys, np.full(frames, 1.6)])
    yaw = np.radians(np.linspace(-12.0, 12.0, frames))
    targets = eyes + np.column_stack([np.sin(yaw), np.cos(yaw), np.full(frames, 0.05)]) * 50.0
    path = make_path(eyes, targets, PAPER_RESOLUTION, fov_y=60.0, near=0.5, far=4.0 * half, fps=30.0)
    return Sample(scene, path, SKY_TOML)
