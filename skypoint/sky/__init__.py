"""The sky: CIE standard general skies, the sun, and the sky cut into elements
(paper §3.1). Imports no GL (STYLE: two tiers).

    sky = load_sky("sky.toml")
    elements = split_sky(sky, elements=471)
"""
from skypoint.sky.model import Sky, make_sky, make_sun
from skypoint.sky.place import ScenePlace, SunPlace
from skypoint.sky.spec import load_sky, sky_from_dict
from skypoint.sky.split import split_sky
from skypoint.sky.types import SkyElements, Sun

__all__ = ["ScenePlace", "Sky", "SkyElements", "Sun", "SunPlace", "load_sky", "make_sky", "make_sun", "sky_from_dict",
           "split_sky"]
