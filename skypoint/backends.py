"""The light engine's visibility backends chosen by name: "raycast"
(skypoint.light.raycast, open3d/Embree rays), "gpu" (skypoint.gl.gpu_visibility,
shadow maps) and "auto" (gpu on a hardware OpenGL 4.3 context, raycast on a
software one or none). Above skypoint.gl, so skypoint.light imports no GL.

    from skypoint.backends import IlluminanceEngine, compute_illuminance
    engine = IlluminanceEngine(scene, elements, sun, backend="auto")
"""
from __future__ import annotations

from skypoint.errors import InputError
from skypoint.gl.gpu_visibility import GpuVisibility
from skypoint.light import illuminance as light
from skypoint.light.raycast import RaycastBackend

BACKENDS = ("auto", "gpu", "raycast")
#: The visibility backend classes by name (each has .name and .default_residual).
VISIBILITY: dict[str, type] = {"raycast": RaycastBackend, "gpu": GpuVisibility}


def choose_backend(backend: str) -> str:
    """Resolve "auto": gpu when a hardware OpenGL 4.3 context exists, else raycast."""
    if backend not in BACKENDS:
        raise InputError(f"unknown backend '{backend}'; valid: {', '.join(BACKENDS)}")
    if backend != "auto":
        return backend
    try:
        from skypoint.gl.context import is_software, shared_context

        return "raycast" if is_software(shared_context()) else "gpu"
    except Exception:  # no GL at all: the ray caster always works
        return "raycast"


def visibility_backend(backend: str) -> type:
    """The backend class of a name ("auto" resolved by choose_backend)."""
    return VISIBILITY[choose_backend(backend)]


def default_residual(backend: str, samples: int = 1) -> str:
    """The residual estimator "auto" means for a backend by name: pooled on
    raycast with one sample per element, sampled with several, scaled on gpu
    (RaycastBackend.default_residual, GpuVisibility.default_residual)."""
    return visibility_backend(backend).default_residual(samples)


class IlluminanceEngine(light.IlluminanceEngine):
    """skypoint.light.illuminance.IlluminanceEngine with its visibility backend
    chosen by name: backend "auto" | "gpu" | "raycast"; the other arguments its."""

    def __init__(self, scene, elements, sun, backend: str = "auto", **options):
        super().__init__(scene, elements, sun, visibility_backend(backend), **options)


def compute_illuminance(scene, elements, sun, points, normals, lod=None, *, backend: str = "auto", **options):
    """skypoint.light.illuminance.compute_illuminance with its backend chosen by name."""
    return light.compute_illuminance(scene, elements, sun, points, normals, lod,
                                     backend=visibility_backend(backend), **options)
