"""`skypoint render`: a direct still image of one frame (paper §3), the reference."""
from __future__ import annotations

import os
from pathlib import Path

import click

from skypoint.cli.options import BOUNCES_OPTION, check_exposure, light_options, scene_options

EXTENSIONS = (".png", ".exr")


@click.command(name="render")
@click.argument("scene", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--sky", "sky_file", required=True, type=click.Path(dir_okay=False), help="Sky file (TOML).")
@click.option("--path", "path_file", required=True, type=click.Path(dir_okay=False), help="Camera path (JSON).")
@click.option("--frame", required=True, type=int, help="Frame index of the path (0-based).")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="OUT.png (tone-mapped) or OUT.exr (linear + lux).")
@click.option("--lod-granularity", type=click.Choice(["polygon", "pixel"]), default=None,
              help="polygon: the paper's per-polygon LOD; pixel: each pixel's sample as a database point. "
                   "[default: pixel where --lod-pool can pool (raycast, --samples 1), else polygon]")
@click.option("--lod-pool", "lod_pool", type=click.IntRange(min=1), default=None,
              help="raycast: the LOD residual's shadowing shared by the K x K pixels of one plane around each pixel "
                   "(K odd; 1: each pixel samples its own). [default: 5 with per-pixel LOD on raycast, else 1] "
                   "See docs/lod.md#pooled.")
@click.option("--regions", type=click.IntRange(min=1), default=2, show_default=True, help="Adaptive shadow-map regions, near to far (gpu).")
@click.option("--samples", type=click.IntRange(1, 16), default=1, show_default=True,
              help="Visibility samples per (pixel, element); more give smoother skylight (false-colour studies).")
@click.option("--exposure", type=float, default=0.0, show_default=True, callback=check_exposure,
              help="Exposure shift in stops (PNG).")
@click.option("--falsecolour", is_flag=True, help="PNG: illuminance in false colour with a lux legend.")
@click.option("--scale", type=click.FloatRange(min=0.0, min_open=True), default=None, help="False colour: lux at the top of the scale.")
@click.option("--log", "log_decades", type=click.FloatRange(min=0.0), default=0.0, help="False colour: log scale over this many decades.")
@click.option("--contour", is_flag=True, help="False colour: contour lines at the legend steps.")
@light_options
@BOUNCES_OPTION
@scene_options
def command(scene, sky_file, path_file, frame, out, no_lod, mu, lod_granularity, lod_pool, elements, backend, regions, samples,
            exposure, falsecolour, scale, log_decades, contour, bounces=0, scene_lod=None, materials=None) -> None:
    """Render frame K of PATH lit by the sky and the sun with shadows (adaptive shadow maps, per-polygon LOD)."""
    from skypoint.camera.path import load_path
    from skypoint.errors import InputError, OutputError
    from skypoint.render.still import check_frame, describe_lod, render_frame, still_lod
    from skypoint.light.still_pooled import check_pool
    from skypoint.scene import load_scene
    from skypoint.sky import load_sky

    out_path = Path(out)
    ext = out_path.suffix.lower()
    if ext not in EXTENSIONS:
        raise InputError(f"unknown output extension '{out_path.suffix}'; valid: {', '.join(EXTENSIONS)}", out)
    if falsecolour and ext != ".png":
        raise InputError("--falsecolour writes a PNG", out)
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError("cannot write: the folder does not exist or is not writable", out)
    if lod_pool is not None:
        check_pool(lod_pool)
    lod_granularity, lod_pool = still_lod(backend, samples, lod_granularity, lod_pool)
    cam = load_path(path_file)
    check_frame(cam, frame)
    from skypoint.sky.place import scene_place

    mesh = load_scene(list(scene), lod=scene_lod, materials=materials)
    cam = cam.relative_to(mesh.origin)      # the path file is in world coordinates
    sky = load_sky(sky_file, place=scene_place(mesh))   # the scene's origin and CRS: the sun's place
    if sky.place is not None:
        click.echo(sky.place.describe(), err=True)
    img = render_frame(mesh, sky, cam, frame, lod=not no_lod, elements=elements, mu=mu, backend=backend,
                       n_regions=regions, granularity=lod_granularity, samples=samples, pool=lod_pool,
                       bounces=bounces)
    write_still(img, sky, out_path, exposure, falsecolour, scale, log_decades, contour)
    used = img.elements_used[img.elements_used > 0]
    click.echo(f"wrote {out}: frame {frame}, {img.seconds['total']:.2f} s, "
               f"mean {used.mean() if used.size else 0:.0f} sky elements per pixel, "
               f"{describe_lod(not no_lod, lod_granularity, lod_pool)}", err=True)


def write_still(img, sky, out: Path, exposure: float, falsecolour: bool, scale, log_decades: float,
                contour: bool) -> None:
    """EXR: linear RGB + lux; PNG: the common tone map, or false colour."""
    import numpy as np

    from skypoint.render.falsecolour import FalseColourScale, falsecolour_image, nice_maximum
    from skypoint.render.frames_io import write_exr, write_png
    from skypoint.points.tonemap import exposure_for_sky, to_8bit

    if out.suffix.lower() == ".exr":
        write_exr(out, img.linear, np.nan_to_num(img.lux, nan=0.0))
    elif falsecolour:
        fc = FalseColourScale(scale or nice_maximum(img.lux), log_decades=log_decades)
        write_png(out, falsecolour_image(img.lux, fc, contours=contour))
    else:
        write_png(out, to_8bit(img.linear, exposure_for_sky(sky, exposure)))
