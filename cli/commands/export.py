"""`skypoint export DB --out OUT.mp4|DIR [--format mp4|png|exr] [--frames A:B] [--by colour|sunhours]`,
and the shadow study `--times A/B [--step S] [--frame K] [--sky SKY.toml] [--no-clock]`."""
from __future__ import annotations

import click

from skypoint.cli.options import MEMORY_OPTION, POINT_METHOD_OPTION, check_exposure, say_memory


@click.command(name="export")
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(), help="OUT.mp4, or a folder for png/exr frames.")
@click.option("--format", "fmt", default=None, help="mp4, png or exr (default: mp4 for *.mp4, else png).")
@click.option("--frames", "frames", default=None, help="A:B (A included, B excluded) or K: render only these.")
@click.option("--exposure", "stops", default=0.0, show_default=True, type=float, callback=check_exposure,
              help="Exposure change in stops from the path's automatic exposure.")
@click.option("--colouring", default=None, help="Which colouring of the database (default: the latest).")
@click.option("--by", "by", type=click.Choice(["colour", "sunhours"]), default="colour", show_default=True,
              help="colour: the database's colouring; sunhours: false colour of --hours with a scale bar.")
@click.option("--hours", "hours_file", default=None, type=click.Path(dir_okay=False),
              help="With --by sunhours: HOURS.npz written by `skypoint sunhours` for this database.")
@click.option("--scale", "scale_max", default=None, type=click.FloatRange(min=0.0, min_open=True),
              help="With --by sunhours: hours at the top of the scale (default: the largest, rounded up).")
@click.option("--times", "times", default=None,
              help="Shadow study: START/END ISO 8601 times with zone (2026-03-21T09:00+01:00/15:00), relit "
                   "from the stored sky visibility at each instant.")
@click.option("--step", "step", default=None, help="With --times: the step between instants (default 15min).")
@click.option("--frame", "frame", default=None, type=int,
              help="With --times: draw every instant from this path frame (else frames and instants are zipped).")
@click.option("--sky", "sky_file", default=None, type=click.Path(dir_okay=False),
              help="With --times: SKY.toml whose [sun] is moved (default: the database's latest colouring's sky).")
@click.option("--no-clock", "no_clock", is_flag=True, help="With --times: no time and sun in the corner.")
@POINT_METHOD_OPTION
@MEMORY_OPTION
@click.option("--quiet", is_flag=True, help="No progress bar.")
def command(db: str, out: str, fmt: str | None, frames: str | None, stops: float, colouring: str | None,
            by: str, hours_file: str | None, scale_max: float | None, times: str | None, step: str | None,
            frame: int | None, sky_file: str | None, no_clock: bool, method: str, memory: int | None,
            quiet: bool) -> None:
    """Render the stored flythrough to an H.264 MP4, PNG frames or linear EXR
    frames (RGB cd/m^2 + lux), with one exposure for the whole path; or, with
    --by sunhours, its points in the false colour of their hours of sun."""
    from skypoint.errors import InputError
    from skypoint.render.export import export_frames, open_source, parse_frames
    from skypoint.render.frames_io import check_format

    fmt = check_format(fmt, out)  # before the database is read
    study = {"--step": step, "--frame": frame, "--sky": sky_file, "--no-clock": no_clock or None}
    if times is None and any(v is not None for v in study.values()):
        name = next(k for k, v in study.items() if v is not None)
        raise InputError(f"{name} goes with --times (the shadow study)", name)
    if times is not None:
        from skypoint.preprocess.visibility import database_scene, require_visibility
        from skypoint.render.study import export_study

        if by != "colour":
            raise InputError("--times relights the database's colours; it does not go with --by sunhours", "--by")
        if sky_file is not None and colouring is not None:
            raise InputError("give --sky or --colouring for the study's sky, not both", "--sky")
        result, plan = export_study(db, out, times, step, frame, frames, sky_file, colouring, fmt, stops, method,
                                    clock=not no_clock, progress=not quiet, require_visibility=require_visibility,
                                    database_scene=database_scene)
        if plan.note():
            click.echo(plan.note(), err=True)
        click.echo(f"wrote {result.frames} frames to {result.out} in {result.seconds:.1f} s", err=True)
        return
    if by == "sunhours":
        from skypoint.render.sunhours_frames import legend_overlay, sunhours_source

        if hours_file is None:
            raise InputError("--by sunhours needs --hours HOURS.npz (written by skypoint sunhours)", "--hours")
        if colouring is not None:
            raise InputError("--colouring goes with --by colour (--by sunhours draws the hours)", "--colouring")
        source, scale = sunhours_source(db, hours_file, scale_max)
        extra = {"exposure": 1.0, "overlay": legend_overlay(scale)}
    else:
        if hours_file is not None or scale_max is not None:
            raise InputError("--hours and --scale go with --by sunhours", "--hours" if hours_file else "--scale")
        source, extra = open_source(db, colouring, memory), {}
        click.echo(say_memory(memory, click.get_current_context().get_parameter_source("memory").name != "DEFAULT"),
                   err=True)
    result = export_frames(source, out, fmt, parse_frames(frames, source.path.n_frames), stops, method,
                           progress=not quiet, **extra)
    click.echo(f"wrote {result.frames} frames to {result.out} in {result.seconds:.1f} s", err=True)
