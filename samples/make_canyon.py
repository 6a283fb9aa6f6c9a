"""Writes samples/canyon: a long street canyon (W = 10 m, H = 10 m, 400 m long)
with a grid of floor and wall sensor points, the textbook case for sky view
factors (centre of the floor: W / sqrt(W^2 + 4H^2) of the unobstructed sky).

Run: python samples/make_canyon.py [OUT_DIR]   (the files are committed too)
Then: skypoint illuminance samples/canyon/scene.obj --sky samples/skies/uniform.toml \
          --points samples/canyon/sensors.npz --out lux.npz
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from skypoint.samples.geometry import MeshBuilder, boxes, quad
from skypoint.scene.obj import write_obj

W, H, LENGTH = 10.0, 10.0, 400.0


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    mb = MeshBuilder()
    ground = mb.material("ground", (0.2, 0.2, 0.2))
    wall = mb.material("wall", (0.5, 0.45, 0.4))
    mb.add(*quad(-W / 2, -LENGTH / 2, W / 2, LENGTH / 2), ground)
    lo = np.array([[-W / 2 - 20, -LENGTH / 2, 0], [W / 2, -LENGTH / 2, 0]])
    hi = np.array([[-W / 2, LENGTH / 2, H], [W / 2 + 20, LENGTH / 2, H]])
    mb.add(*boxes(lo, hi), wall)
    write_obj(mb.build("canyon"), out / "scene.obj")
    # sensors: across the floor at 0.01 m height, and up the east wall's inner face
    xs = np.linspace(-W / 2 + 0.5, W / 2 - 0.5, 11)  # x = 0, the floor centre, is sensor 5
    floor = np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, 0.01)])
    zs = np.linspace(0.5, H - 0.5, 10)
    wallp = np.column_stack([np.full_like(zs, W / 2 - 0.01), np.zeros_like(zs), zs])
    normals = np.concatenate([np.tile([0.0, 0.0, 1.0], (11, 1)), np.tile([-1.0, 0.0, 0.0], (10, 1))])
    np.savez(out / "sensors.npz", points=np.concatenate([floor, wallp]), normals=normals)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "canyon")
