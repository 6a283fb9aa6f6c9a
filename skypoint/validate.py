"""Small checks shared by the file readers: unknown keys, numbers, JSON/TOML
errors turned into InputError with a line number."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

from skypoint.errors import InputError

#: Largest |coordinate| (m) of a scene vertex or camera: past any projected map
#: coordinate (UTM northings reach 10,000 km); float32 positions step 1 m there.
MAX_COORDINATE_M = 1e7


def check_keys(table: dict, allowed: Iterable[str], path: str | Path | None, where: str) -> None:
    """Reject keys not in `allowed`, listing the valid ones."""
    allowed = list(allowed)
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise InputError(f"unknown key '{unknown[0]}' in {where}; valid keys: {', '.join(allowed)}", path)


def number(value: Any, name: str, path: str | Path | None, *, positive: bool = False,
           low: float | None = None, high: float | None = None, open_low: bool = False,
           open_high: bool = False) -> float:
    """A finite float within bounds, or InputError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"'{name}' must be a number, got {value!r}", path)
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"'{name}' must be finite, got {value!r}", path)
    if positive and v <= 0:
        raise InputError(f"'{name}' must be positive, got {value!r}", path)
    if low is not None and (v < low or (open_low and v == low)):
        raise InputError(f"'{name}' must be {'>' if open_low else '>='} {low}, got {value!r}", path)
    if high is not None and (v > high or (open_high and v == high)):
        raise InputError(f"'{name}' must be {'<' if open_high else '<='} {high}, got {value!r}", path)
    return v


def load_json(path: str | Path) -> Any:
    """Parse a JSON file; a syntax error names the line."""
    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", p)
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc.msg} (column {exc.colno})", p, exc.lineno) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", p) from None
