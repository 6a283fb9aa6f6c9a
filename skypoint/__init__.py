"""skypoint: a city mesh and a known camera flythrough turned into an on-disk
point database lit by the sun and the whole sky with shadows, played back fast.

Tiers (each package imports only those below it; pyproject's import-linter
contracts check it): cli > render | preprocess | samples | testing > backends
> gl > db | light | points > sky > camera > scene > geometry > base (errors,
validate, jit, constants, defaults). The core, everything below ``skypoint.gl``,
imports no GL; ``skypoint.gl`` owns every moderngl import (STYLE: two tiers).
"""
__version__ = "0.1.0"

#: The Python API's entry points, imported on first use (so `import skypoint`
#: loads neither GL nor numba): name -> module.
_API = {
    "load_scene": "skypoint.scene",
    "load_path": "skypoint.camera",
    "load_sky": "skypoint.sky",
    "preprocess": "skypoint.preprocess",
    "relight": "skypoint.preprocess",
    "open_database": "skypoint.db",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'skypoint' has no attribute {name!r}")
