"""Writes a generated sample to disk: DIR/scene.obj (+ .mtl), DIR/path.json, DIR/sky.toml."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from skypoint.camera.path import CameraPath
from skypoint.errors import OutputError
from skypoint.scene import Scene
from skypoint.scene.obj import write_obj


@dataclass(frozen=True)
class Sample:
    """A generated scene with its flythrough and sky (TOML text)."""

    scene: Scene
    path: CameraPath
    sky_toml: str


def write_sample(sample: Sample, out: str | Path) -> dict[str, Path]:
    """Write the sample's three files into `out` (created if needed)."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = {"scene": out / "scene.obj", "path": out / "path.json", "sky": out / "sky.toml"}
        write_obj(sample.scene, files["scene"])
        files["path"].write_text(json.dumps(sample.path.to_json(), indent=1) + "\n")
        files["sky"].write_text(sample.sky_toml)
    except OSError as exc:
        raise OutputError(f"cannot write the sample: {exc.strerror}", out) from None
    return files
