"""Points spread evenly over a scene's surface (area-weighted triangles,
uniform inside each), with the triangles' normals: sample points for the
sunlight-hours tests and bench/sunhours.py that need no GL acquisition."""
from __future__ import annotations

import numpy as np

from skypoint.scene import Scene


def surface_points(scene: Scene, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) float32 positions and (n, 3) float32 unit normals (right-hand rule
    of each triangle's corners), local to the scene's origin."""
    rng = np.random.default_rng(seed)
    v = np.asarray(scene.vertices, np.float64)
    t = np.asarray(scene.triangles, np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    tri = rng.choice(len(t), n, p=area / area.sum())
    u, w = rng.random(n), rng.random(n)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    pos = a[tri] + u[:, None] * (b - a)[tri] + w[:, None] * (c - a)[tri]
    return pos.astype(np.float32), (cross[tri] / area[tri, None]).astype(np.float32)
