"""Tiny CityJSON and CityGML files for the city reader tests."""
from __future__ import annotations

import copy
import json
from pathlib import Path

BOX_VERTICES = [[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0], [0, 0, 5], [10, 0, 5], [10, 10, 5], [0, 10, 5]]
#: Counter-clockwise seen from outside: ground, roof, four walls.
BOX_SHELL = [[[0, 3, 2, 1]], [[4, 5, 6, 7]], [[0, 1, 5, 4]], [[1, 2, 6, 5]], [[2, 3, 7, 6]], [[3, 0, 4, 7]]]
BOX_SEMANTICS = {"surfaces": [{"type": "GroundSurface"}, {"type": "RoofSurface"}, {"type": "WallSurface"}],
                 "values": [[0, 1, 2, 2, 2, 2]]}


def cityjson_doc(lods=("2",), hole: bool = False, crs: str = "https://www.opengis.net/def/crs/EPSG/0/7415") -> dict:
    """A 10 x 10 x 5 m box (Solid, semantics) at RD (1000, 2000) per LoD; hole: a 10 x 5 m wall with a 2 x 1 m hole."""
    verts = [[x * 1000, y * 1000, z * 1000] for x, y, z in BOX_VERTICES]
    if hole:
        verts += [[4000, 0, 2000], [4000, 0, 3000], [6000, 0, 3000], [6000, 0, 2000]]
        geoms = [{"type": "MultiSurface", "lod": "2", "boundaries": [[[0, 1, 5, 4], [8, 9, 10, 11]]],
                  "semantics": {"surfaces": [{"type": "WallSurface"}], "values": [0]}}]
    else:
        geoms = [{"type": "Solid", "lod": lod, "boundaries": [copy.deepcopy(BOX_SHELL)],
                  "semantics": copy.deepcopy(BOX_SEMANTICS)} for lod in lods]
    return {"type": "CityJSON", "version": "2.0",
            "transform": {"scale": [0.001, 0.001, 0.001], "translate": [1000.0, 2000.0, 0.0]},
            "metadata": {"referenceSystem": crs},
            "CityObjects": {"b1": {"type": "Building", "geometry": geoms}}, "vertices": verts}


def write_cityjson(path: Path, doc: dict | None = None, **kw) -> Path:
    path.write_text(json.dumps(doc if doc is not None else cityjson_doc(**kw)))
    return path


CITYGML = """<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" xmlns:bldg="http://www.opengis.net/citygml/building/2.0"
 xmlns:gml="http://www.opengis.net/gml">
 <gml:boundedBy><gml:Envelope srsName="EPSG:32632" srsDimension="3"/></gml:boundedBy>
 <core:cityObjectMember><bldg:Building gml:id="b1">
  <bldg:boundedBy><bldg:RoofSurface><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>
   <gml:Polygon><gml:exterior><gml:LinearRing>
    <gml:posList srsDimension="3">0 0 5 10 0 5 10 10 5 0 10 5 0 0 5</gml:posList>
   </gml:LinearRing></gml:exterior></gml:Polygon>
  </gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>
 </bldg:Building></core:cityObjectMember>
</core:CityModel>
"""
