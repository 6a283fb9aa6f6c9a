"""`skypoint preprocess SCENE... --path PATH.json --sky SKY.toml --db DB`:
acquire the points a camera path sees, measure their nearest approach to it,
and colour them under a sky (paper §4). Rerunning resumes an interrupted run;
another sky recolours the same points."""
from __future__ import annotations

import sys
import time

import click

from skypoint.cli.options import BOUNCES_OPTION, RESIDUAL_OPTION, light_options, scene_options


@click.command(name="preprocess")
@click.argument("scene", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--path", "path_file", required=True, type=click.Path(dir_okay=False), help="Camera path (JSON).")
@click.option("--sky", "sky_file", type=click.Path(dir_okay=False), default=None,
              help="Sky file (TOML). Without it the points are acquired but not coloured.")
@click.option("--db", "db_file", required=True, type=click.Path(dir_okay=False),
              help="Point database (created if missing, resumed or recoloured if not).")
@click.option("--quiet", is_flag=True, help="No progress bars.")
@click.option("--max-splat-px", type=int, default=None,
              help="Largest reach (px, 1-8) of a point's splat, in acquisition and playback (a new database; "
                   "default 8). Smaller acquires more points and draws silhouettes closer to the mesh.")
@click.option("--relightable", is_flag=True,
              help="Also store each point's sky visibility (as `skypoint visibility`), for `skypoint relight`.")
@click.option("--workers", type=int, default=None,
              help="Colour on an embedded Dask cluster of N worker processes on this machine (1: in this process).")
@click.option("--scheduler", default=None, envvar="SKYPOINT_SCHEDULER", show_envvar=True,
              help="Colour on the workers of a running Dask scheduler, e.g. tcp://HOST:8786 (see docs/farm.md).")
@light_options
@RESIDUAL_OPTION
@BOUNCES_OPTION
@scene_options
def command(scene: tuple[str, ...], path_file: str, sky_file: str | None, db_file: str, backend: str,
            no_lod: bool, mu: float | None, elements: int | None, quiet: bool, lod_residual: str,
            max_splat_px: int | None, relightable: bool = False, workers: int | None = None,
            scheduler: str | None = None, bounces: int = 0, scene_lod: str | None = None,
            materials: str | None = None) -> None:
    """Preprocess a camera path into an on-disk point database."""

    from skypoint.camera.path import load_path
    from skypoint.preprocess import preprocess
    from skypoint.preprocess.farm import check_workers, start_farm
    from skypoint.errors import InputError
    from skypoint.scene import load_scene

    if mu is not None and not (mu > 0 and mu < float("inf")):
        raise InputError(f"--mu must be a positive number, got {mu}")
    check_workers(workers)
    if workers is not None and scheduler is not None:
        source = click.get_current_context().get_parameter_source("scheduler")
        if source == click.core.ParameterSource.ENVIRONMENT:
            scheduler = None            # the command line's --workers over the environment's scheduler
        else:
            raise InputError("give --workers N or --scheduler ADDRESS, not both")
    # Read every input before the database is touched: a bad file creates nothing.
    scene_data = load_scene(list(scene), lod=scene_lod, materials=materials)
    path = load_path(path_file).relative_to(scene_data.origin)     # the path file is in world coordinates
    sky = sky_text = None
    if sky_file is not None:
        from skypoint.sky.spec import sky_for_scene

        sky, sky_text = sky_for_scene(sky_file, scene_data)
        if sky.place is not None:
            click.echo(sky.place.describe())
    bars: dict = {}

    def progress(stage: str, done: int, total: int) -> None:
        if quiet:
            return
        from tqdm import tqdm

        bar = bars.get(stage)
        if bar is None:
            unit = "frame" if stage == "frames" else "pt"
            bar = bars[stage] = tqdm(total=total, initial=done, desc=stage, unit=unit, file=sys.stderr,
                                     unit_scale=stage != "frames", leave=True)
        bar.update(done - bar.n)

    t0 = time.perf_counter()
    # the cluster before the database: a scheduler that does not answer leaves nothing written
    farm = start_farm(workers, scheduler) if sky is not None else None
    try:
        report = preprocess(scene_data, path, db_file, sky=sky, sky_toml=sky_text, lod=not no_lod, mu=mu,
                            elements=elements, backend=backend, residual=lod_residual, progress=progress,
                            max_splat_px=max_splat_px, relightable=relightable, farm=farm, bounces=bounces)
    finally:
        for bar in bars.values():
            bar.close()
        if farm is not None:
            farm.close()
    total = time.perf_counter() - t0
    parts = [f"{report.points} points ({report.new_points} new, {report.frames_acquired} of {report.frames} "
             f"frames acquired in {report.seconds['acquire']:.1f} s)"]
    if report.colour is not None:
        c = report.colour
        took = f" in {report.seconds['colour']:.1f} s" if c.status != "already coloured" else ""
        parts.append(f"colour: {c.status}{took} ({c.elements} sky elements, "
                     f"{'LOD mu=%.4g' % c.mu if c.mu is not None else 'no LOD'})")
    else:
        parts.append("colour: none (no --sky)")
    if report.visibility is not None:
        v = report.visibility
        parts.append(f"visibility: {v.status} in {report.seconds['visibility']:.1f} s ({v.cells} sky cells, "
                     f"{v.bytes_per_point} B a point)")
    per = report.size_bytes / report.points if report.points else 0.0
    parts.append(f"database {report.db}: {report.size_bytes / 1e6:.1f} MB ({per:.1f} B/point); "
                 f"total {total:.1f} s")
    click.echo("\n".join(parts))
