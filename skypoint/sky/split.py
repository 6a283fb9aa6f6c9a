"""`split_sky`: a Sky cut into SkyElements by name ("adaptive", "tregenza",
"reinhart:N"), the one entry point the light engines call."""
from __future__ import annotations

import math

from skypoint import defaults
from skypoint.errors import InputError
from skypoint.sky.elements import (adaptive_cells, elements_from_cells, parse_method,
                                   tregenza_bounds)
from skypoint.sky.model import Sky
from skypoint.sky.quadrature import cell_integrals
from skypoint.sky.types import SkyElements


def split_sky(sky: Sky, elements: int | None = None, epsilon: float | None = None,
              method: str = "adaptive") -> SkyElements:
    """Sky elements of `sky`.

    adaptive: about `elements` elements (within 1 or 3 of it: a cut adds 1 or
    3), or every element's energy integral of L dw <= `epsilon` (cd/m^2 sr).
    Neither given: the sky file's [sampling], else the paper's 471. Fixed
    methods ignore both. InputError for elements < 1, epsilon <= 0, a bad method.
    """
    try:
        kind, subdivision = parse_method(method)
    except ValueError as exc:
        raise InputError(str(exc), sky.source) from None
    if elements is not None and epsilon is not None:
        raise InputError("give either elements or epsilon, not both", sky.source)
    if elements is not None and (isinstance(elements, bool) or int(elements) != elements or elements < 1):
        raise InputError(f"the number of sky elements must be an integer >= 1, got {elements!r}", sky.source)
    if elements is not None and elements > defaults.SKY.max_elements:
        raise InputError(f"the number of sky elements must be at most {defaults.SKY.max_elements:,} (the cap an "
                         f"epsilon has), got {elements!r}", sky.source)
    if epsilon is not None and not (math.isfinite(epsilon) and epsilon > 0.0):
        raise InputError(f"epsilon must be a positive number (cd/m^2 sr), got {epsilon!r}", sky.source)

    if kind != "adaptive":
        bounds = tregenza_bounds(subdivision)
        ints = cell_integrals(sky.luminance, bounds, defaults.SKY.cell_gauss_nodes)
        return elements_from_cells(bounds, ints, sky.colour, float("nan"), method)

    if elements is None and epsilon is None:
        elements, epsilon = sky.default_elements, sky.default_epsilon
        if elements is None and epsilon is None:
            elements = defaults.SKY.elements
    try:
        bounds, ints, eps = adaptive_cells(sky.luminance, elements=None if epsilon is not None else int(elements),
                                           epsilon=epsilon, sun_direction=_split_sun(sky))
    except ValueError as exc:
        raise InputError(str(exc), sky.source) from None
    return elements_from_cells(bounds, ints, sky.colour, eps, "adaptive")


def _split_sun(sky: Sky):
    """The sun direction around which the split is refined: only for skies
    whose luminance is relative to the sun (its aureole) and a sun above the horizon."""
    if sky.sun is None or not sky.needs_sun or sky.sun.direction[2] <= 0.0:
        return None
    return sky.sun.direction
