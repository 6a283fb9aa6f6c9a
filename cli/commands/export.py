"""`skypoint export DB --out OUT.mp4|DIR [--format mp4|png|exr] [--frames A:B] [--by colour|sunhours]`."""
from __future__ import annotations

import click

from skypoint.cli.options import POINT_METHOD_OPTION, check_exposure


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
@POINT_METHOD_OPTION
@click.option("--quiet", is_flag=True, help="No progress bar.")
def command(db: str, out: str, fmt: str | None, frames: str | None, stops: float, colouring: str | None,
            by: str, hours_file: str | None, scale_max: float | None, method: str, quiet: bool) -> None:
    """Render the stored flythrough to an H.264 MP4, PNG frames or linear EXR
    frames (RGB cd/m^2 + lux), with one exposure for the whole path; or, with
    --by sunhours, its points in the false colour of their hours of sun."""
    from skypoint.errors import InputError
    from skypoint.render.export import export_frames, open_source, parse_frames
    from skypoint.render.frames_io import check_format

    fmt = check_format(fmt, out)  # before the database is read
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
        source, extra = open_source(db, colouring), {}
    result = export_frames(source, out, fmt, parse_frames(frames, source.path.n_frames), stops, method,
                           progress=not quiet, **extra)
    click.echo(f"wrote {result.frames} frames to {result.out} in {result.seconds:.1f} s", err=True)
