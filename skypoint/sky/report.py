"""The `skypoint sky --json` document (DESIGN.md's contract plus extra fields)."""
from __future__ import annotations

import math

import numpy as np

from skypoint.sky.model import Sky
from skypoint.sky.types import SkyElements


def elements_json(sky: Sky, elements: SkyElements) -> dict:
    """JSON-ready dict: epsilon (null for fixed splits), elements (direction,
    solid_angle, luminance, plus bounds [Z0, Z1, A0, A1] rad, mean_luminance
    and colour), sun ({direction, direct_normal_illuminance, altitude, azimuth,
    colour} or null) and horizontal_illuminance = sum L cos Z dw (lux)."""
    mean = elements.mean_luminance if elements.mean_luminance is not None else elements.luminance
    items = [
        {"direction": elements.directions[i].tolist(), "solid_angle": float(elements.solid_angle[i]),
         "luminance": float(elements.luminance[i]), "mean_luminance": float(mean[i]),
         "bounds": elements.bounds[i].tolist(), "colour": elements.colour[i].tolist()}
        for i in range(len(elements))
    ]
    sun = None
    if sky.sun is not None:
        sun = {"direction": sky.sun.direction.tolist(),
               "direct_normal_illuminance": sky.sun.direct_normal_illuminance,
               "altitude": sky.sun.altitude_deg, "azimuth": sky.sun.azimuth_deg,
               "colour": sky.sun.colour.tolist()}
    eps = elements.epsilon
    return {
        "epsilon": eps if math.isfinite(eps) else None,
        "method": elements.method,
        "type": sky.type,
        "zenith_luminance": sky.zenith_luminance,
        "fingerprint": sky.fingerprint(),
        "elements": items,
        "sun": sun,
        "horizontal_illuminance": float(np.sum(elements.energy * elements.directions[:, 2])),
        "sky_colour": sky.sky_colour.tolist(),
    }
