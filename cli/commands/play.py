"""`skypoint play DB [--benchmark]`: the flythrough in a window, or its speed offscreen."""
from __future__ import annotations

import json

import click

from skypoint.cli.options import MEMORY_OPTION, POINT_METHOD_OPTION, check_exposure, say_memory


@click.command(name="play")
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("--benchmark", is_flag=True, help='Render the path offscreen as fast as possible; print JSON {"fps", "points"}.')
@click.option("--exposure", "stops", default=0.0, show_default=True, type=float, callback=check_exposure,
              help="Exposure change in stops from the path's automatic exposure.")
@click.option("--colouring", default=None, help="Which colouring of the database (default: the latest).")
@POINT_METHOD_OPTION
@MEMORY_OPTION
@click.option("--frames", "frames", default=None, help="With --benchmark: A:B or K, draw only these path frames.")
@click.option("--screenshots", "shots", default=".", show_default=True, type=click.Path(file_okay=False),
              help="Folder for S screenshots.")
def command(db: str, benchmark: bool, stops: float, colouring: str | None, method: str, memory: int | None,
            frames: str | None, shots: str) -> None:
    """Play the stored flythrough at its fps. Keys: space play/pause, left/right
    step, [ ] speed, mouse drag + W/A/D (Z back, Q/E down/up) fly, R back to
    the path, - = exposure, S screenshot, H HUD, Esc quit."""
    import time

    from skypoint.render.export import open_source, parse_frames

    started = time.perf_counter()
    source = open_source(db, colouring, memory)
    click.echo(say_memory(memory, click.get_current_context().get_parameter_source("memory").name != "DEFAULT"),
               err=True)
    if benchmark:
        from skypoint.render.play import benchmark as run_benchmark

        click.echo(json.dumps(run_benchmark(source, method, log=lambda line: click.echo(line, err=True),
                                            started=started, frames=parse_frames(frames, source.path.n_frames))))
        return
    from skypoint.render.play import PlayWindow

    PlayWindow(source, stops, method, shots, log=lambda line: click.echo(line, err=True)).run()
