"""`skypoint export DB --out OUT.mp4|DIR [--format mp4|png|exr] [--frames A:B]`."""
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
@POINT_METHOD_OPTION
@MEMORY_OPTION
@click.option("--quiet", is_flag=True, help="No progress bar.")
def command(db: str, out: str, fmt: str | None, frames: str | None, stops: float, colouring: str | None,
            method: str, memory: int | None, quiet: bool) -> None:
    """Render the stored flythrough to an H.264 MP4, PNG frames or linear EXR
    frames (RGB cd/m^2 + lux), with one exposure for the whole path."""
    from skypoint.render.export import export_frames, open_source, parse_frames
    from skypoint.render.frames_io import check_format

    fmt = check_format(fmt, out)  # before the database is read
    source = open_source(db, colouring, memory)
    click.echo(say_memory(memory, click.get_current_context().get_parameter_source("memory").name != "DEFAULT"),
               err=True)
    result = export_frames(source, out, fmt, parse_frames(frames, source.path.n_frames), stops, method,
                           progress=not quiet)
    click.echo(f"wrote {result.frames} frames to {result.out} in {result.seconds:.1f} s", err=True)
