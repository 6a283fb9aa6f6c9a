"""A small, quick, good-looking street grid for the demo and the tests.

A 5x5 grid of blocks, each split into lots with buildings of varied height,
facade colour and roof shape (flat or gabled), dark roads and light
pavements, and a 3-second flythrough down a street and round a corner.
"""
from __future__ import annotations

import numpy as np

from skypoint.camera.path import interpolate, make_path
from skypoint.samples.geometry import MeshBuilder, boxes, gable_roofs, quad
from skypoint.samples.writer import Sample

BLOCK = 30.0
STREET = 12.0
BLOCKS = 5
RESOLUTION = (400, 240)
FRAMES = 72
FPS = 24.0

# Facade albedos (linear RGB): plaster, ochre, brick, sandstone, blue-grey, white.
FACADES = {"plaster": (0.55, 0.50, 0.42), "ochre": (0.55, 0.36, 0.14), "brick": (0.38, 0.14, 0.09),
           "sandstone": (0.50, 0.42, 0.30), "bluegrey": (0.25, 0.30, 0.36), "white": (0.70, 0.70, 0.66)}

SKY_TOML = """# Clear sky (CIE type 12), afternoon sun in the south-west: long shadows
# across the streets and a bright, bluish sky.
[sky]
type = 12
horizontal_illuminance = 16000.0

[sun]
altitude = 32.0
azimuth = 225.0
direct_normal_illuminance = 70000.0

[sampling]
elements = 256
"""


def townscape_sample(seed: int = 0) -> Sample:
    """The demo street grid with its path and sky."""
    rng = np.random.default_rng(seed)
    mb = MeshBuilder()
    pitch = BLOCK + STREET
    extent = BLOCKS * pitch
    road = mb.material("road", (0.06, 0.06, 0.065))
    pave = mb.material("pavement", (0.30, 0.29, 0.27))
    roof_mats = [mb.material("roof_tile", (0.30, 0.12, 0.08)), mb.material("roof_slate", (0.12, 0.13, 0.15))]
    facade_mats = [mb.material(name, rgb) for name, rgb in FACADES.items()]
    lo_ext = -extent / 2 - STREET / 2
    mb.add(*quad(lo_ext - 500, lo_ext - 500, -lo_ext + 500, -lo_ext + 500, 0.0), road)  # reaches the far plane
    for bx in range(BLOCKS):
        for by in range(BLOCKS):
            x0 = -extent / 2 + bx * pitch
            y0 = -extent / 2 + by * pitch
            mb.add(*quad(x0 - 2, y0 - 2, x0 + BLOCK + 2, y0 + BLOCK + 2, 0.15), pave)
            nx, ny = rng.integers(2, 4), rng.integers(2, 4)
            xs = x0 + np.sort(np.concatenate([[0, BLOCK], rng.uniform(0.25, 0.75, nx - 1) * BLOCK]))
            ys = y0 + np.sort(np.concatenate([[0, BLOCK], rng.uniform(0.25, 0.75, ny - 1) * BLOCK]))
            for i in range(nx):
                for j in range(ny):
                    lo = np.array([[xs[i] + 0.3, ys[j] + 0.3, 0.15]])
                    h = rng.choice([7.0, 10.0, 13.0, 16.0, 22.0, 30.0], p=[0.15, 0.25, 0.25, 0.15, 0.12, 0.08])
                    hi = np.array([[xs[i + 1] - 0.3, ys[j + 1] - 0.3, h + rng.uniform(-1, 1)]])
                    mb.add(*boxes(lo, hi), facade_mats[rng.integers(len(facade_mats))])
                    if h <= 16.0 and rng.random() < 0.6:
                        mb.add(*gable_roofs(lo, hi, np.array([rng.uniform(2.5, 4.5)])), roof_mats[rng.integers(2)])
    scene = mb.build("townscape")
    # The path: up the street between block columns 1 and 2 (x = sx), then
    # round the corner into the street between block rows 2 and 3 (y = sy).
    sx = -extent / 2 + 2 * pitch - STREET / 2
    sy = -extent / 2 + 3 * pitch - STREET / 2
    keys_e = np.array([[sx, -extent / 2 - 20, 3.0], [sx, -45.0, 4.0], [sx, sy - 13, 5.0],
                       [sx + 8, sy - 1, 6.0], [sx + 70, sy, 8.0]])
    keys_t = np.array([[sx, 0.0, 5.0], [sx, 45.0, 6.0], [sx + 25, sy + 15, 6.0],
                       [sx + 60, sy + 1, 6.0], [sx + 140, sy, 5.0]])
    eyes = interpolate(keys_e, FRAMES, "catmull-rom")
    targets = interpolate(keys_t, FRAMES, "catmull-rom")
    path = make_path(eyes, targets, RESOLUTION, fov_y=55.0, near=0.3, far=600.0, fps=FPS)
    return Sample(scene, path, SKY_TOML)
