"""numba, configured once for skypoint's compiled loops.

numba's default threading layer probes TBB first and warns about the older
TBB that open3d ships; the work-queue layer aborts the process when two
threads launch parallel loops at once (play's prefetch thread relights
chunks while the cpu point renderer draws), so skypoint takes OpenMP (GNU
libgomp, which open3d needs anyway): thread-safe, no probe.
"""
from __future__ import annotations

import numba

numba.config.THREADING_LAYER = "omp"

__all__ = ["numba"]
