"""`skypoint visibility DB [SCENE...]`: store each point's visibility of the
fixed sky basis, so `skypoint relight` lights any sky without casting sky rays.
The scene comes from the files the database records (or SCENE...); a rerun
resumes a killed one."""
from __future__ import annotations

import sys

import click

from skypoint import defaults
from skypoint.cli.options import scene_options


#: The most bytes a point's stored visibility may take (the issue's bound: a
#: city of millions of points keeps its visibility beside its colours).
MAX_BYTES_PER_POINT = 256


def progress_bar(quiet: bool, desc: str):
    """(progress(done, total), close()) drawing one tqdm bar on stderr (nothing when quiet)."""
    bars: dict = {}

    def progress(done: int, total: int) -> None:
        if quiet:
            return
        from tqdm import tqdm

        bar = bars.get("bar")
        if bar is None:
            bar = bars["bar"] = tqdm(total=total, initial=done, desc=desc, unit="pt", file=sys.stderr,
                                     unit_scale=True, leave=True)
        bar.update(done - bar.n)

    def close() -> None:
        for bar in bars.values():
            bar.close()
    return progress, close


@click.command(name="visibility")
@click.argument("db_file", type=click.Path(dir_okay=False))
@click.argument("scene", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--cells", type=click.IntRange(min=3, max=2048), default=None,
              help=f"Sky cells of equal solid angle (a new visibility; default {defaults.RELIGHT.cells}).")
@click.option("--bits", type=click.Choice(["1", "2", "4", "8"]), default=None,
              help=f"Bits per cell: 2^bits - 1 rays per cell and point (default {defaults.RELIGHT.bits}).")
@click.option("--batch-points", type=click.IntRange(min=1), default=defaults.RELIGHT.batch_points, show_default=True,
              help="Points per committed batch (whole chunks): what a killed run loses at most.")
@click.option("--workers", type=int, default=None,
              help="Cast the rays on an embedded Dask cluster of N worker processes (1: in this process).")
@click.option("--scheduler", default=None, envvar="SKYPOINT_SCHEDULER", show_envvar=True,
              help="Cast the rays on the workers of a running Dask scheduler, e.g. tcp://HOST:8786 (docs/farm.md).")
@click.option("--bounces", type=int, default=None,
              help="Store the interreflection gathers relight needs for up to N bounces (0: none; default: the most "
                   f"of the database's colourings and {defaults.BOUNCE.bounces}).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@scene_options
def command(db_file: str, scene: tuple[str, ...], cells: int | None, bits: str | None, batch_points: int,
            workers: int | None, scheduler: str | None, quiet: bool, bounces: int | None = None,
            scene_lod: str | None = None, materials: str | None = None) -> None:
    """Store the sky visibility of every point (what relight needs)."""
    import time

    from skypoint.db import open_database
    from skypoint.errors import DatabaseError, InputError
    from skypoint.preprocess.visibility import compute_visibility, database_scene
    from skypoint.light.sky_basis import sky_basis

    if cells is not None or bits is not None:
        want = sky_basis(cells or defaults.RELIGHT.cells, int(bits or defaults.RELIGHT.bits))
        if want.bytes_per_point > MAX_BYTES_PER_POINT:
            raise InputError(f"--cells {want.cells} at --bits {want.bits} takes {want.bytes_per_point} bytes a point, "
                             f"more than {MAX_BYTES_PER_POINT}")
    from pathlib import Path

    from skypoint.preprocess.farm import check_workers, start_farm

    check_workers(workers)
    if bounces is not None:
        from skypoint.light.bounce import check_bounces

        check_bounces(bounces)
    if not Path(db_file).is_file():
        raise DatabaseError("no such database", db_file)
    farm = start_farm(workers, scheduler)  # a scheduler that does not answer: before the database is opened
    try:
        db = open_database(db_file, "w")
    except BaseException:
        if farm is not None:
            farm.close()
        raise
    progress, close = progress_bar(quiet, "visibility")
    t0 = time.perf_counter()
    try:
        scene_data = database_scene(db, list(scene), scene_lod, materials)
        report = compute_visibility(db, scene_data, cells=cells, bits=None if bits is None else int(bits),
                                    batch_points=batch_points, progress=progress, farm=farm, bounces=bounces)
    finally:
        close()
        db.close()
        if farm is not None:
            farm.close()
    click.echo(f"visibility: {report.status} for {report.points} points ({report.cells} cells, {report.bits} bits, "
               f"{report.bytes_per_point} B a point; bounce gathers for {report.bounces}) in "
               f"{time.perf_counter() - t0:.1f} s")
