"""CityGML 2.0 / 3.0 (.gml, .xml; gzip-compressed or not) to a Scene in world
coordinates, read as a stream: one city object member is in memory at a time
(xml.etree.ElementTree.iterparse, each member cleared once read).

Geometry comes from the lod{n}<Geometry> properties (lod1Solid ... lod4MultiSurface,
CityGML 3.0's lod{n}MultiSurface / lod{n}Solid, dem:tin of a TINRelief):
gml:Polygon / gml:Triangle / gml:Rectangle, with gml:posList or gml:pos
(srsDimension) or gml:coordinates. Each polygon keeps the class of its nearest
semantic element (RoofSurface, WallSurface, Window, Door, BuildingInstallation,
TINRelief, ...; city.SEMANTIC_CLASS). An xlink:href to a polygon (a Solid made
of the boundary surfaces' polygons) is not read twice. Each object's (Building,
BuildingPart, ...) highest LoD is taken unless `lod` names one.
"""
from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import numpy as np

from skypoint.errors import InputError
from skypoint.scene.city import GZIP_ERRORS, SEMANTIC_CLASS, Builder, class_of, gzip_error, read_bytes_stream
from skypoint.scene.core import Scene
from skypoint.scene.crs import normalise_crs

GML_ID = ("{http://www.opengis.net/gml}id", "{http://www.opengis.net/gml/3.2}id")
XLINK_HREF = "{http://www.w3.org/1999/xlink}href"
#: Elements of the root that hold one city object each.
MEMBERS = {"cityObjectMember", "featureMember", "member", "featureMembers"}
#: City objects inside another whose LoD is chosen on their own.
PARTS = {"BuildingPart", "BridgePart", "TunnelPart", "consistsOfBuildingPart"}
POLYGONS = {"Polygon", "Triangle", "Rectangle"}
LOD_PROPERTY = re.compile(r"^lod([0-4])[A-Z]")
DEFAULT_TIN_LOD = 2


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


class _Reader:
    def __init__(self, path: Path, lod: str | None):
        self.path = path
        self.lod = None if lod is None else str(lod)
        self.builder = Builder()
        self.srs: str | None = None
        self.version = "?"
        self.lods_present: Counter = Counter()
        self.lods_taken: Counter = Counter()
        self.xlinks = Counter()

    def feature(self, elem: ET.Element) -> None:
        ids = {}
        for e in elem.iter():
            if _local(e.tag) in POLYGONS:
                for key in GML_ID:
                    if e.get(key):
                        ids[e.get(key)] = e
        objects: list[list] = [[]]
        self.walk(elem, "other", objects[0], None, False, ids, objects)
        for cands in objects:
            if not cands:
                continue
            lods = {c[0] for c in cands}
            self.lods_present.update(lods)
            take = self.lod if self.lod is not None else max(lods, key=int)
            if take not in lods:
                continue
            self.lods_taken[take] += 1
            for lod, cls, poly, flip in cands:
                if lod == take:
                    self.polygon(poly, cls, flip)

    def walk(self, e, cls, obj, lod, flip, ids, objects) -> None:
        name = _local(e.tag)
        if name in PARTS and name != "consistsOfBuildingPart":
            obj = []
            objects.append(obj)
        if name in SEMANTIC_CLASS:
            cls = class_of(name)
        m = LOD_PROPERTY.match(name)
        if m:
            lod = m.group(1)
        elif name == "tin" and lod is None:
            lod = self.tin_lod
        if name == "TINRelief":
            self.tin_lod = str(DEFAULT_TIN_LOD)
            for c in e:
                if _local(c.tag) == "lod" and (c.text or "").strip().isdigit():
                    self.tin_lod = c.text.strip()
        if name in POLYGONS:
            if lod is not None:
                obj.append((lod, cls, e, flip))
            return
        if name == "OrientableSurface" and e.get("orientation") == "-":
            flip = not flip
        href = e.get(XLINK_HREF)
        if href is not None and len(e) == 0 and lod is not None:
            target = href.split("#")[-1]
            self.xlinks["to polygons read where they are defined" if target in ids else "unresolved"] += 1
            return
        for c in e:
            self.walk(c, cls, obj, lod, flip, ids, objects)

    tin_lod = str(DEFAULT_TIN_LOD)

    def polygon(self, poly: ET.Element, cls: str, flip: bool) -> None:
        rings = []
        for c in poly:
            n = _local(c.tag)
            if n in ("exterior", "interior", "outerBoundaryIs", "innerBoundaryIs"):
                for ring in c:
                    pts = self.ring(ring)
                    if pts is not None:
                        if n in ("exterior", "outerBoundaryIs"):
                            rings.insert(0, pts)
                        else:
                            rings.append(pts)
        if not rings:
            self.builder.counts["polygons"] += 1
            self.builder.counts["degenerate"] += 1
            return
        self.builder.add_polygon(rings, cls, flip=flip)

    def ring(self, ring: ET.Element) -> np.ndarray | None:
        rows = []
        for c in ring:
            n = _local(c.tag)
            if n == "posList":
                dim = int(c.get("srsDimension") or c.get("dimension") or ring.get("srsDimension") or 3)
                vals = np.array((c.text or "").split(), np.float64)
                if dim not in (2, 3) or vals.size % dim:
                    raise InputError(f"a posList of {vals.size} numbers is not {dim}-dimensional points", self.path)
                pts = vals.reshape(-1, dim)
                if dim == 2:
                    pts = np.column_stack([pts, np.zeros(len(pts))])
                return pts
            if n == "pos":
                vals = [float(x) for x in (c.text or "").split()]
                rows.append(vals + [0.0] * (3 - len(vals)))
            elif n == "coordinates":
                for tup in (c.text or "").split():
                    vals = [float(x) for x in tup.split(",")]
                    rows.append(vals + [0.0] * (3 - len(vals)))
        return np.asarray(rows, np.float64).reshape(-1, 3) if rows else None

    def scene(self) -> Scene:
        if self.lod is not None and not self.lods_taken:
            have = ", ".join(sorted(self.lods_present, key=int)) or "none"
            raise InputError(f"no object has LoD {self.lod} (the file has LoD {have})", self.path)
        crs = normalise_crs(self.srs, self.path)
        scene = self.builder.scene(self.path, crs=crs)
        taken = ", ".join(f"{lod} ({n} objects)" for lod, n in sorted(self.lods_taken.items()))
        how = f"LoD {self.lod} as asked" if self.lod is not None else "each object's highest LoD"
        refs = "".join(f"; {n} xlinks {k}" for k, n in self.xlinks.items() if k == "unresolved")
        warnings.warn(f"{self.path}: CityGML {self.version}, {crs or 'no CRS stated'}; {how}: {taken}; "
                      f"{self.builder.repair_line()}{refs}", stacklevel=3)
        return scene


def read_citygml(path: Path, lod: str | None = None) -> Scene:
    """A CityGML file (gzip or not) -> Scene (world coordinates, crs set)."""
    path = Path(path)
    r = _Reader(path, lod)
    depth = 0
    root = None
    try:
        with read_bytes_stream(path) as f:
            for event, elem in ET.iterparse(f, events=("start", "end")):
                if event == "start":
                    depth += 1
                    if root is None:
                        root = elem
                        ns = elem.tag[1:].split("}")[0] if elem.tag.startswith("{") else ""
                        m = re.search(r"citygml/(\d\.\d)", ns)
                        r.version = m.group(1) if m else "?"
                    if r.srs is None and elem.get("srsName"):
                        r.srs = elem.get("srsName")
                    continue
                depth -= 1
                if depth == 1:
                    if _local(elem.tag) in MEMBERS:
                        for feature in elem:
                            r.feature(feature)
                    elem.clear()
                    root.remove(elem)
                elif depth == 0 and len(r.builder.tris) == 0 and r.builder.counts["polygons"] == 0:
                    r.feature(elem)   # a file that is one feature, without members
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        raise InputError(f"malformed XML: {exc.msg if hasattr(exc, 'msg') else exc}", path, line) from None
    except GZIP_ERRORS as exc:
        raise gzip_error(path, exc) from None
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"malformed CityGML coordinates ({exc})", path) from None
    return r.scene()


READERS = {".gml": read_citygml, ".xml": read_citygml}
