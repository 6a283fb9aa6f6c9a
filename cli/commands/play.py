"""`skypoint play DB [--benchmark] [--time ISO8601]`: the flythrough in a
window, or its speed offscreen; with --time relit at that instant."""
from __future__ import annotations

import json
from pathlib import Path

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
@click.option("--time", "when", default=None, metavar="ISO8601",
              help="Relight the points at this instant with zone (2026-03-21T09:00+01:00) from the stored sky "
                   "visibility; , . step a quarter hour, < > a day, T runs a day cycle.")
@click.option("--sky", "sky_file", default=None, type=click.Path(dir_okay=False),
              help="With --time: SKY.toml whose [sun] is moved (default: the colouring's sky).")
def command(db: str, benchmark: bool, stops: float, colouring: str | None, method: str, memory: int | None,
            frames: str | None, shots: str, when: str | None, sky_file: str | None) -> None:
    """Play the stored flythrough at its fps. Keys: space play/pause, left/right
    step, [ ] speed, mouse drag + W/A/D (Z back, Q/E down/up) fly, R back to
    the path, - = exposure, S screenshot, H HUD, , . < > T time of day
    (with --time), Esc quit."""
    import time

    from skypoint.errors import InputError
    from skypoint.render.export import open_source, parse_frames
    from skypoint.sky.clock import parse_instant

    started = time.perf_counter()
    instant = None if when is None else parse_instant(when, "--time")
    if instant is not None and memory is None:
        raise InputError("--time relights the streamed chunks; leave out --memory all", "--memory")
    if sky_file is not None and instant is None:
        raise InputError("--sky goes with --time (the sky whose sun is moved)", "--sky")
    clock = colours = None
    if instant is not None:  # its errors (no visibility: which command adds it) before the points are read
        from skypoint.errors import DatabaseError
        from skypoint.preprocess.visibility import database_scene, require_visibility
        from skypoint.render.play_time import play_clock

        if not Path(db).is_file():
            raise DatabaseError("no such database", db)
        clock, colours = play_clock(db, instant, sky_file, colouring, require_visibility, database_scene)
    source = open_source(db, colouring, memory)
    click.echo(say_memory(memory, click.get_current_context().get_parameter_source("memory").name != "DEFAULT"),
               err=True)
    if benchmark:
        from skypoint.render.play import benchmark as run_benchmark

        click.echo(json.dumps(run_benchmark(source, method, log=lambda line: click.echo(line, err=True),
                                            started=started, frames=parse_frames(frames, source.path.n_frames),
                                            clock=clock, colours=colours)))
        return
    from skypoint.render.play import PlayWindow

    note = None if clock is not None else _time_note(db)
    PlayWindow(source, stops, method, shots, log=lambda line: click.echo(line, err=True), clock=clock,
               colours=colours, time_note=note).run()


def _time_note(db: str) -> str:
    """What the time keys log (once) when play runs without a clock."""
    from skypoint.db import open_database
    from skypoint.preprocess.visibility import stored_basis

    with open_database(db, mode="r") as d:
        has = stored_basis(d) is not None
    if not has:
        return "time keys: the database has no sky visibility to relight from; run `skypoint visibility DB` first"
    return "time keys: no time to step; start play with --time ISO8601 (e.g. 2026-03-21T12:00+01:00)"
