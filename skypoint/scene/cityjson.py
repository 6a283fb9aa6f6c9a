"""CityJSON 1.1 / 2.0 (.city.json, .json) and CityJSONSeq (.city.jsonl, the
tiles 3D BAG serves: a CityJSON header line, then one CityJSONFeature a line),
gzip-compressed or not, to a Scene in world coordinates.

`transform` (scale, translate) is applied in float64; geometry templates
(GeometryInstance) are placed by their matrix at their reference vertex;
MultiSurface / CompositeSurface / Solid / MultiSolid / CompositeSolid and
TINRelief are read; each surface keeps its semantic class (city.SEMANTIC_CLASS)
as the triangle's group. Each object's highest LoD is taken unless `lod` names one.
"""
from __future__ import annotations

import json
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

from skypoint.errors import InputError
from skypoint.scene.city import GZIP_ERRORS, Builder, class_of, gzip_error, text_stream
from skypoint.scene.core import Scene
from skypoint.scene.crs import normalise_crs

SURFACE_TYPES = {"MultiSurface": 1, "CompositeSurface": 1, "Solid": 2, "MultiSolid": 3, "CompositeSolid": 3}
#: Geometry types without surfaces: skipped.
NON_SURFACE_TYPES = {"MultiPoint", "MultiLineString"}
#: City object types whose unlabelled surfaces get a class of their own.
OBJECT_CLASS = {"TINRelief": "terrain"}


def lod_key(lod: str) -> tuple[float, str]:
    try:
        return float(lod), lod
    except ValueError:
        return -1.0, lod


class _Reader:
    def __init__(self, path: Path, lod: str | None):
        self.path = path
        self.lod = None if lod is None else str(lod)
        self.builder = Builder(shared=True)
        self.chunks: list[np.ndarray] = []
        self.n_vertices = 0
        self.scale = np.ones(3)
        self.translate = np.zeros(3)
        self.templates: list = []
        self.template_vertices = np.zeros((0, 3))
        self.lods_present: Counter = Counter()
        self.lods_taken: Counter = Counter()
        self.objects = 0
        self.version = "?"
        self.crs: str | None = None

    def header(self, doc: dict) -> None:
        if not isinstance(doc, dict) or doc.get("type") != "CityJSON":
            raise InputError("not a CityJSON file (no \"type\": \"CityJSON\")", self.path)
        self.version = str(doc.get("version", "?"))
        t = doc.get("transform")
        if t is not None:
            self.scale = np.asarray(t["scale"], np.float64)
            self.translate = np.asarray(t["translate"], np.float64)
        tpl = doc.get("geometry-templates")
        if tpl:
            self.templates = tpl.get("templates", [])
            self.template_vertices = np.asarray(tpl.get("vertices-templates", []), np.float64).reshape(-1, 3)
        self.crs = normalise_crs((doc.get("metadata") or {}).get("referenceSystem"), self.path)

    def add_vertices(self, raw, transformed: bool = True) -> tuple[np.ndarray, int]:
        v = np.asarray(raw, np.float64).reshape(-1, 3)
        if transformed:
            v = v * self.scale + self.translate
        start = self.n_vertices
        self.chunks.append(v)
        self.n_vertices += len(v)
        return v, start

    def city_objects(self, objects: dict, vertices: np.ndarray, offset: int) -> None:
        for oid, obj in objects.items():
            geoms = obj.get("geometry") or []
            if not geoms:
                continue
            usable = []
            for g in geoms:
                t = g.get("type")
                if t in NON_SURFACE_TYPES:
                    continue
                if t == "GeometryInstance":
                    tpl_index = g.get("template")
                    if not isinstance(tpl_index, int) or not 0 <= tpl_index < len(self.templates):
                        raise InputError(f"CityObject '{oid}': geometry template {tpl_index} does not exist "
                                         f"({len(self.templates)} templates)", self.path)
                    usable.append((str(self.templates[tpl_index].get("lod")), g))
                elif t in SURFACE_TYPES:
                    usable.append((str(g.get("lod")), g))
                else:
                    raise InputError(f"CityObject '{oid}': unknown geometry type '{t}' (known: "
                                     f"{', '.join(sorted(SURFACE_TYPES) + ['GeometryInstance'])})", self.path)
            if not usable:
                continue
            self.objects += 1
            lods = {lod for lod, _ in usable}
            self.lods_present.update(lods)
            take = self.lod if self.lod is not None else max(lods, key=lod_key)
            if take not in lods:
                continue
            self.lods_taken[take] += 1
            default = OBJECT_CLASS.get(obj.get("type"), "other")
            for lod, g in usable:
                if lod == take:
                    self.geometry(oid, g, vertices, offset, default)

    def geometry(self, oid: str, g: dict, vertices: np.ndarray, offset: int, default: str) -> None:
        if g["type"] == "GeometryInstance":
            tpl = self.templates[g["template"]]
            ref = g.get("boundaries") or [None]
            if not isinstance(ref[0], int) or not 0 <= ref[0] < len(vertices):
                raise InputError(f"CityObject '{oid}': GeometryInstance reference vertex {ref[0]} out of range "
                                 f"({len(vertices)} vertices)", self.path)
            m = np.asarray(g.get("transformationMatrix", np.eye(4).ravel()), np.float64).reshape(4, 4)
            placed = self.template_vertices @ m[:3, :3].T + m[:3, 3] + vertices[ref[0]]
            placed, start = self.add_vertices(placed, transformed=False)
            if tpl.get("type") not in SURFACE_TYPES:
                raise InputError(f"CityObject '{oid}': unknown template geometry type '{tpl.get('type')}'",
                                 self.path)
            self.surfaces(oid, tpl, placed, start, default)
        else:
            self.surfaces(oid, g, vertices, offset, default)

    def surfaces(self, oid: str, g: dict, vertices: np.ndarray, offset: int, default: str) -> None:
        depth = SURFACE_TYPES[g["type"]]
        sem = g.get("semantics") or {}
        kinds = [class_of(s.get("type")) for s in sem.get("surfaces", [])]
        n = len(vertices)

        def walk(b, values, level):
            for i, item in enumerate(b):
                v = values[i] if isinstance(values, list) and i < len(values) else None
                if level > 1:
                    walk(item, v, level - 1)
                    continue
                idx = [np.asarray(ring, np.int64) for ring in item]
                for ring in idx:
                    if ring.ndim != 1 or (len(ring) and (ring.min() < 0 or ring.max() >= n)):
                        bad = ring.max() if ring.ndim == 1 and len(ring) and ring.max() >= n else ring.min()
                        raise InputError(f"CityObject '{oid}': vertex index {bad} out of range ({n} vertices)",
                                         self.path)
                if not idx:
                    continue
                cls = kinds[v] if isinstance(v, int) and 0 <= v < len(kinds) else default
                self.builder.add_polygon([vertices[r] for r in idx], cls, [r + offset for r in idx])

        walk(g.get("boundaries") or [], sem.get("values"), depth)

    def scene(self) -> Scene:
        if self.lod is not None and not self.lods_taken:
            have = ", ".join(sorted(self.lods_present, key=lod_key)) or "none"
            raise InputError(f"no object has LoD {self.lod} (the file has LoD {have})", self.path)
        vertices = np.concatenate(self.chunks) if self.chunks else np.zeros((0, 3))
        scene = self.builder.scene(self.path, vertices, self.crs)
        taken = ", ".join(f"{lod} ({n} objects)" for lod, n in sorted(self.lods_taken.items(),
                                                                    key=lambda kv: lod_key(kv[0])))
        how = f"LoD {self.lod} as asked" if self.lod is not None else "each object's highest LoD"
        warnings.warn(f"{self.path}: CityJSON {self.version}, {self.crs or 'no CRS stated'}; {how}: {taken}; "
                      f"{self.builder.repair_line()}", stacklevel=3)
        return scene


def read_cityjson(path: Path, lod: str | None = None) -> Scene:
    """A CityJSON or CityJSONSeq file (gzip or not) -> Scene (world coordinates, crs set)."""
    path = Path(path)
    r = _Reader(path, lod)
    name = path.name.lower().removesuffix(".gz")
    try:
        with text_stream(path) as f:
            if name.endswith(".jsonl"):
                _read_seq(r, f)
            else:
                text = f.read()
                try:
                    doc = json.loads(text)
                except json.JSONDecodeError as exc:
                    if exc.msg != "Extra data":
                        raise InputError(f"malformed JSON: {exc.msg} (column {exc.colno})", path, exc.lineno) from None
                    import io

                    _read_seq(r, io.StringIO(text))
                else:
                    r.header(doc)
                    vertices, start = r.add_vertices(doc.get("vertices", []))
                    r.city_objects(doc.get("CityObjects") or {}, vertices, start)
    except GZIP_ERRORS as exc:
        raise gzip_error(path, exc) from None
    except UnicodeDecodeError:
        raise InputError("not a text file (CityJSON is UTF-8 JSON)", path) from None
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"malformed CityJSON ({type(exc).__name__}: {exc})", path) from None
    return r.scene()


def _read_seq(r: _Reader, f) -> None:
    header_seen = False
    for lineno, line in enumerate(f, 1):
        if not line.strip():
            continue
        try:
            doc = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"malformed JSON line: {exc.msg} (column {exc.colno})", r.path, lineno) from None
        if not header_seen:
            r.header(doc)
            header_seen = True
            if doc.get("vertices"):
                vertices, start = r.add_vertices(doc["vertices"])
                r.city_objects(doc.get("CityObjects") or {}, vertices, start)
            continue
        if not isinstance(doc, dict) or doc.get("type") != "CityJSONFeature":
            raise InputError(f"expected a CityJSONFeature, got type {doc.get('type') if isinstance(doc, dict) else doc!r}",
                             r.path, lineno)
        vertices, start = r.add_vertices(doc.get("vertices", []))
        r.city_objects(doc.get("CityObjects") or {}, vertices, start)
    if not header_seen:
        raise InputError("empty CityJSONSeq file", r.path)


READERS = {".json": read_cityjson, ".jsonl": read_cityjson}   # .city.json and .city.jsonl: Path.suffix
