"""A materials TOML (`--materials FILE`): albedo per semantic class, overriding
the readers' defaults (city.CLASS_ALBEDO) and an OBJ's per-group Kd alike.

    [classes]
    roof = [0.2, 0.2, 0.2]     # linear RGB reflectance, each in [0, 1]
    wall = [0.5, 0.45, 0.4]
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Mapping

import numpy as np

from skypoint.errors import InputError
from skypoint.scene.core import Scene


def load_materials(path: str | Path) -> dict[str, tuple[float, float, float]]:
    """The [classes] table of a materials TOML; InputError naming the file and key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        doc = tomllib.loads(text)
    except FileNotFoundError:
        raise InputError("no such file", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the materials file ({exc})", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML: {exc}", path) from None
    extra = sorted(set(doc) - {"classes"})
    if extra:
        raise InputError(f"unknown table or key '{extra[0]}' (a materials file has only [classes])", path)
    classes = doc.get("classes")
    if not isinstance(classes, dict):
        raise InputError("no [classes] table (e.g. [classes] roof = [0.2, 0.2, 0.2])", path)
    out = {}
    for key, value in classes.items():
        ok = (isinstance(value, list) and len(value) == 3
              and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and 0 <= x < 1
                      for x in value))
        if not ok:
            raise InputError(f"[classes] {key} = {value!r}: an albedo is three numbers in [0, 1) (linear RGB; "
                             "at 1 or more the light bouncing between surfaces would not converge)", path,
                             _key_line(text, key))
        out[key.lower()] = (float(value[0]), float(value[1]), float(value[2]))
    return out


def apply_materials(scene: Scene, classes: Mapping[str, tuple[float, float, float]]) -> Scene:
    """The scene with each triangle of a named class (its group) given that albedo."""
    if not classes:
        return scene
    albedo = scene.albedo.copy()
    for i, name in enumerate(scene.group_names):
        if name.lower() in classes:
            albedo[scene.group == i] = np.asarray(classes[name.lower()], np.float32)
    from dataclasses import replace

    return replace(scene, albedo=albedo)


def _key_line(text: str, key: str) -> int | None:
    """1-based line of `key = ...` in the TOML text (tomllib keeps no lines), or None."""
    import re

    pattern = re.compile(r"^\s*(?:" + re.escape(key) + r'|"' + re.escape(key) + r'"|\'' + re.escape(key)
                         + r"\')\s*=")
    for k, line in enumerate(text.splitlines(), 1):
        if pattern.match(line):
            return k
    return None
