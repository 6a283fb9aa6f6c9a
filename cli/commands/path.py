"""`skypoint path`: a street-level camera path through a city model, for a
city that came without a flythrough (skypoint/camera/street.py)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import click


@click.command(name="path")
@click.argument("scene", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Camera path to write (JSON).")
@click.option("--terrain", multiple=True, type=click.Path(dir_okay=False),
              help="Terrain mesh the streets lie on (repeatable). Without it the model's own ground is used, or "
                   "flat ground at its lowest point, written beside the path as OUT_ground.obj.")
@click.option("--frames", type=click.IntRange(min=2), default=150, show_default=True, help="Frames of the path.")
@click.option("--resolution", type=(click.IntRange(min=1), click.IntRange(min=1)), default=(640, 360),
              show_default=True, help="Image width and height (px).")
@click.option("--fov", "fov_y", type=click.FloatRange(1.0, 150.0), default=60.0, show_default=True,
              help="Vertical field of view (degrees).")
@click.option("--fps", type=click.FloatRange(min=0.0, min_open=True), default=30.0, show_default=True,
              help="Frames per second of playback and export.")
def command(scene, out, terrain, frames, resolution, fov_y, fps) -> None:
    """A street-level flythrough of SCENE (its buildings): the longest walk along open ground, 1.7 m above it."""
    from dataclasses import replace

    from skypoint.camera.street import flat_ground, ground_file_for, ground_obj, street_path
    from skypoint.errors import OutputError
    from skypoint.scene import common_crs, load_scene, with_origin

    out_path = Path(out)
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError("cannot write: the folder does not exist or is not writable", out)
    buildings = load_scene(list(scene))
    # the street generator works in the buildings' local coordinates; the files it writes are in world ones
    ground = load_scene(list(terrain), origin=buildings.origin) if terrain else None
    if ground is not None:
        common_crs([buildings, ground])
    street = street_path(buildings, ground, frames, resolution, fov_y, fps)
    world_path = street.path.to_world(buildings.origin)
    written = [out_path]
    ground_file = ground_file_for(out_path)
    flat = flat_ground(buildings) if street.ground_missing else None
    if flat is not None:
        flat = with_origin(replace(flat, origin=buildings.origin), (0.0, 0.0, 0.0))     # world coordinates
        written.append(ground_file)
    tmp = [p.with_name(f".{p.name}.writing-{os.getpid()}") for p in written]
    try:   # both files or neither
        tmp[0].write_text(json.dumps(world_path.to_json(), indent=1) + "\n")
        if flat is not None:
            tmp[1].write_text(ground_obj(flat))
        for t, p in zip(tmp, written):
            os.replace(t, p)
    except OSError as exc:
        for t in tmp:
            t.unlink(missing_ok=True)
        raise OutputError(f"cannot write the path ({exc.strerror})", out) from None
    w, h = street.path.resolution
    click.echo(f"wrote {out_path}: {street.path.n_frames} frames at {w}x{h} along {street.length:.0f} m of street")
    if flat is not None:
        z = float(flat.vertices[0, 2])
        click.echo(f"wrote {ground_file}: the streets have no ground in the model; flat ground at z = {z:.2f} m "
                   f"to add to the scene: skypoint preprocess {' '.join(scene)} {ground_file} --path {out_path} ...")
