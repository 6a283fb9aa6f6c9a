"""skypoint: a city mesh and a known camera flythrough turned into an on-disk
point database lit by the sun and the whole sky with shadows, played back fast.

Tiers (each package imports only those below it; pyproject's import-linter
contracts check it): cli > render | preprocess | samples | testing > backends
> gl > db | light | points > sky > camera > scene > geometry > base (errors,
validate, jit, constants, defaults). The core, everything below ``skypoint.gl``,
imports no GL; ``skypoint.gl`` owns every moderngl import (STYLE: two tiers).
"""
__version__ = "0.1.0"
