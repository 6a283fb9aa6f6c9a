"""skypoint: a city mesh and a known camera flythrough turned into an on-disk
point database lit by the sun and the whole sky with shadows, played back fast.

The core (scene, camera path, sky, light maths, database) imports no GL; the
``skypoint.gl`` package owns every moderngl import (STYLE: two tiers).
"""
__version__ = "0.1.0"
