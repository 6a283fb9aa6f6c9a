"""`skypoint illuminance`: sky and sun lux at sensor points, with shadows."""
from __future__ import annotations

import click

from skypoint.cli.options import BOUNCES_OPTION, RESIDUAL_OPTION, light_options, scene_options


@click.command(name="illuminance")
@click.argument("scene_files", metavar="SCENE...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--sky", "sky_file", required=True, type=click.Path(dir_okay=False), help="Sky file (TOML).")
@click.option("--points", "points_file", required=True, type=click.Path(dir_okay=False),
              help="IN.npz with points (N,3) and normals (N,3); optional distance, footprint, cos_view for LOD.")
@click.option("--out", "out_file", required=True, type=click.Path(dir_okay=False),
              help="OUT.npz: sky_lux, sun_lux, indirect_lux, elements_used, sky_rgb (written atomically).")
@click.option("--samples", type=click.IntRange(1, 16), default=16, show_default=True,
              help="Visibility samples per (point, element): jittered rays / shadow maps inside the element. "
                   "Sensor grids are small, so the default buys accuracy (one sample is noisy at single points "
                   "in narrow openings); use 1-4 for millions of points. See docs/validation.md.")
@light_options
@RESIDUAL_OPTION
@BOUNCES_OPTION
@scene_options
def command(scene_files: tuple[str, ...], sky_file: str, points_file: str, out_file: str, backend: str,
            no_lod: bool, elements: int | None, mu: float | None, samples: int, lod_residual: str,
            bounces: int = 0, scene_lod: str | None = None, materials: str | None = None) -> None:
    """Illuminance (lux) from the sky and the sun, with shadows, at the points in IN.npz (paper §3)."""
    import numpy as np

    from skypoint.light.io import read_points, write_result
    from skypoint.backends import compute_illuminance
    from skypoint.scene import load_scene
    from skypoint.sky import load_sky, split_sky

    points, normals, lod = read_points(points_file)
    scene = load_scene(list(scene_files), lod=scene_lod, materials=materials)
    points = points - np.asarray(scene.origin, np.float64)     # IN.npz is in world coordinates
    from skypoint.sky.place import scene_place

    sky = load_sky(sky_file, place=scene_place(scene))   # the scene's origin and CRS: the sun's place
    if sky.place is not None:
        click.echo(sky.place.describe())
    split = split_sky(sky, elements=elements)
    result = compute_illuminance(scene, split, sky.sun, points, normals, None if no_lod else lod,
                                 backend=backend, mu=mu, source=points_file, samples=samples,
                                 residual=lod_residual)
    indirect = np.zeros(len(result))
    if bounces:
        from skypoint.light.bounce import Interreflection

        bounce = Interreflection(scene, sky, bounces)
        try:
            indirect = bounce.indirect(points, normals)
        finally:
            bounce.close()
    write_result(out_file, result, indirect)
    lod_state = "off" if no_lod or lod is None else "on"
    click.echo(f"{len(result)} points, {len(split)} elements, LOD {lod_state}: "
               f"mean sky {result.sky_lux.mean() if len(result) else 0:.6g} lx, "
               f"mean sun {result.sun_lux.mean() if len(result) else 0:.6g} lx"
               + (f", mean indirect {indirect.mean() if len(result) else 0:.6g} lx ({bounces} bounces)"
                  if bounces else "") + f" -> {out_file}")
