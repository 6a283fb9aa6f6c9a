"""`skypoint path`: a street-level camera path through a city model, for a
city that came without a flythrough (skypoint/camera/street.py)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import click

from skypoint.cli.options import scene_options


@click.command(name="path")
@click.argument("scene", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Camera path to write (JSON).")
@click.option("--terrain", multiple=True, type=click.Path(dir_okay=False),
              help="Terrain mesh the streets lie on (repeatable). Without it the model's own ground is used, or "
                   "ground through the buildings' footprint bases, written beside the path as OUT_ground.obj.")
@click.option("--via", multiple=True, metavar="X,Y",
              help="A waypoint in the scene's (world) coordinates, m; repeat for more: the path walks from each to "
                   "the next in order over the open ground (from a single one to the farthest street).")
@click.option("--frames", type=click.IntRange(min=2), default=150, show_default=True, help="Frames of the path.")
@click.option("--resolution", type=(click.IntRange(min=1), click.IntRange(min=1)), default=(640, 360),
              show_default=True, help="Image width and height (px).")
@click.option("--fov", "fov_y", type=click.FloatRange(1.0, 150.0), default=60.0, show_default=True,
              help="Vertical field of view (degrees).")
@click.option("--fps", type=click.FloatRange(min=0.0, min_open=True), default=30.0, show_default=True,
              help="Frames per second of playback and export.")
@scene_options
def command(scene, out, terrain, via, frames, resolution, fov_y, fps, scene_lod, materials) -> None:
    """A street-level flythrough of SCENE (its buildings): the longest walk along its street canyons (or through
    --via waypoints), 1.7 m above the ground, looking along the street."""
    from dataclasses import replace

    from skypoint.camera.street import ground_file_for, ground_obj, street_path
    from skypoint.errors import InputError, OutputError
    from skypoint.scene import common_crs, load_scene, split_groups, with_origin

    out_path = Path(out)
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError("cannot write: the folder does not exist or is not writable", out)
    points = []
    for text in via:
        try:
            x, y = (float(c) for c in text.split(","))
        except ValueError:
            raise InputError(f"--via {text!r} is not a waypoint X,Y (metres)") from None
        points.append((x, y))
    buildings = load_scene(list(scene), lod=scene_lod, materials=materials)
    # the street generator works in the buildings' local coordinates; the files it writes are in world ones
    ground = (load_scene(list(terrain), origin=buildings.origin, lod=scene_lod, materials=materials)
              if terrain else None)
    if ground is None:   # a city file's own terrain (CityJSON TINRelief, CityGML relief) is the ground it walks on
        built, own_terrain = split_groups(buildings, ["terrain"])
        if built is not None and own_terrain is not None:
            buildings, ground = built, own_terrain
    if ground is not None:
        common_crs([buildings, ground])
    street = street_path(buildings, ground, frames, resolution, fov_y, fps, via=points or None)
    world_path = street.path.to_world(buildings.origin)
    written = [out_path]
    ground_file = ground_file_for(out_path)
    flat = street.ground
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
        click.echo(f"wrote {ground_file}: the streets have no ground in the model; ground through the buildings' "
                   f"bases ({flat.n_triangles} triangles) to add to the scene: "
                   f"skypoint preprocess {' '.join(scene)} {ground_file} --path {out_path} ...")
