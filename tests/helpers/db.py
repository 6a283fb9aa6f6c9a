"""Point columns for the database tests, as preprocess stores them."""
from __future__ import annotations

import numpy as np

from skypoint.db.codec import encode_octahedral


def fake_columns(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """n random points' stored columns (positions within 50 m, unit normals, grey albedo)."""
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return {"position": rng.uniform(-50, 50, (n, 3)).astype(np.float32), "normal_oct": encode_octahedral(normals),
            "albedo": np.full((n, 3), 0.3, np.float32), "triangle": rng.integers(0, 100, n).astype(np.int32),
            "footprint": rng.uniform(1e-4, 1e-2, n).astype(np.float32),
            "nearest_distance": rng.uniform(1, 100, n).astype(np.float32),
            "cos_view": rng.uniform(0, 1, n).astype(np.float16)}
