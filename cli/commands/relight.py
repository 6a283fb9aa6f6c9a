"""`skypoint relight DB --sky SKY.toml`: a new colouring from the stored sky
visibility (`skypoint visibility`), the latest afterwards; the sun's shadow
by one ray per point."""
from __future__ import annotations

import click

from skypoint.cli.options import scene_options


@click.command(name="relight")
@click.argument("db_file", type=click.Path(dir_okay=False))
@click.argument("scene", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--sky", "sky_file", required=True, type=click.Path(dir_okay=False), help="Sky file (TOML).")
@click.option("--bounces", type=int, default=None,
              help="Interreflection bounces, lit through the gathers `skypoint visibility` stored "
                   "(default: the latest colouring's).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@scene_options
def command(db_file: str, scene: tuple[str, ...], sky_file: str, quiet: bool, bounces: int | None = None,
            scene_lod: str | None = None, materials: str | None = None) -> None:
    """Colour the database under another sky from its stored visibility."""
    import time

    from skypoint.cli.commands.visibility import progress_bar
    from skypoint.db import open_database
    from skypoint.errors import DatabaseError
    from skypoint.preprocess.relight import relight_database, sky_for_database
    from skypoint.preprocess.visibility import database_scene, require_visibility

    progress, close = progress_bar(quiet, "relight")
    t0 = time.perf_counter()
    from pathlib import Path

    if not Path(db_file).is_file():
        raise DatabaseError("no such database", db_file)
    db = open_database(db_file, "w")
    try:
        require_visibility(db)
        sky, text = sky_for_database(db, sky_file)
        if sky.place is not None:
            click.echo(sky.place.describe())
        report = relight_database(db, sky, text, scene_loader=lambda: database_scene(db, list(scene), scene_lod,
                                                                                       materials),
                                  progress=progress, bounces=bounces)
    finally:
        close()
        db.close()
    click.echo(f"relight: {report.status} {report.points} points ({report.cells} sky cells, {report.bounces} "
               f"bounce{'' if report.bounces == 1 else 's'}) in "
               f"{time.perf_counter() - t0:.1f} s; colouring {report.key}")
