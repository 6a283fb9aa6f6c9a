"""numba, configured once for skypoint's compiled loops.

numba's default threading layer probes TBB first and warns about the older
TBB that open3d ships; the work-queue layer needs nothing, and skypoint calls
its parallel loops from one thread at a time.
"""
from __future__ import annotations

import numba

numba.config.THREADING_LAYER = "workqueue"

__all__ = ["numba"]
