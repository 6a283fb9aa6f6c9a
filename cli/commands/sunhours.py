"""`skypoint sunhours DB [SCENE...] --date YYYY-MM-DD --out OUT.npz|.ply|.las|.laz`: hours of direct sun per point."""
from __future__ import annotations

import click

from skypoint import defaults
from skypoint.cli.options import scene_options


@click.command(name="sunhours")
@click.argument("db_file", metavar="DB", type=click.Path(dir_okay=False))
@click.argument("scene_files", metavar="[SCENE...]", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--date", "date", required=True, help="The day, YYYY-MM-DD (local date in --tz).")
@click.option("--from", "start", default="00:00", show_default=True, help="Local clock time the count starts.")
@click.option("--to", "end", default="24:00", show_default=True, help="Local clock time the count ends.")
@click.option("--step", default=f"{defaults.SUNHOURS.step_minutes:g}min", show_default=True,
              help="Sample step: 1min, 5min, 30s, 1h ... (docs/sunhours.md#accuracy).")
@click.option("--min-altitude", "min_altitude", type=click.FloatRange(-5.0, 90.0, max_open=True),
              default=defaults.SUNHOURS.min_altitude_deg, show_default=True,
              help="Sun altitude (deg) it must be above to count.")
@click.option("--latitude", type=click.FloatRange(-90.0, 90.0), default=None,
              help="Latitude (deg north); default: the database's origin in its CRS.")
@click.option("--longitude", type=click.FloatRange(-180.0, 180.0), default=None,
              help="Longitude (deg east); default: the database's origin in its CRS.")
@click.option("--tz", "tz", default=None,
              help="Time zone of --date/--from/--to: +HH:MM, Z or a name like Europe/Amsterdam "
                   "(default: the zone in force at the place).")
@click.option("--shadow-grid", "grid", default=f"{defaults.SUNHOURS.grid_minutes:g}min", show_default=True,
              help="Time between a point's shadow rays, bisected where two disagree (a shorter shadow can be "
                   "missed); the --step casts a ray at every step.")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="OUT.npz (hours, position), or OUT.ply / OUT.las / OUT.laz (the points with hours beside).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@scene_options
def command(db_file: str, scene_files: tuple[str, ...], date: str, start: str, end: str, step: str,
            min_altitude: float, latitude: float | None, longitude: float | None, tz: str | None, grid: str,
            out: str, quiet: bool, scene_lod: str | None = None, materials: str | None = None) -> None:
    """Hours of direct sun of every point of a database on one day (sun above
    --min-altitude, the point facing it, no shadow), in `skypoint points`
    order. The scene is SCENE... or the files the database was made from."""
    import sys
    from pathlib import Path

    from tqdm import tqdm

    from skypoint.db import open_database
    from skypoint.errors import InputError
    from skypoint.light.sunhours import grid_samples_for, sun_path
    from skypoint.preprocess.export_points import FORMATS
    from skypoint.preprocess.sunhours_db import (check_points, database_place, database_scene, describe_window,
                                                 write_sunhours)
    from skypoint.sky import clock

    if Path(out).suffix.lower() not in FORMATS:
        raise InputError(f"unknown points format '{Path(out).suffix}'; use one of {', '.join(FORMATS)}", out)
    day = clock.parse_date(date)
    t_step = clock.parse_step(step)
    coarse = grid_samples_for(t_step.total_seconds() / 60.0, clock.parse_step(grid, "--shadow-grid").total_seconds() / 60.0)
    t0, t1 = clock.parse_clock(start, "--from"), clock.parse_clock(end, "--to")
    if t1 <= t0:
        raise InputError(f"--to {end} is not after --from {start}", "--to")
    with open_database(db_file, "r") as db:
        check_points(db)
        place = database_place(db, latitude, longitude)
        zone = clock.parse_zone(tz) if tz is not None else clock.zone_at(place.latitude, place.longitude)
        a, b = clock.local_window(day, zone, t0, t1)
        if (b - a) % t_step:
            raise InputError(f"the window {start} to {end} is not a whole number of {step} steps", "--step")
        scene = database_scene(db, scene_files, scene_lod, materials)
        path = sun_path(a, b, t_step, place.latitude, place.longitude, place.convergence_deg, min_altitude)
        click.echo(place.describe())
        click.echo(f"{describe_window(path, zone)}; time zone {clock.zone_name(zone, a)}")
        bar = None if quiet else tqdm(total=db.n_points, desc="sunhours", unit="pt", unit_scale=True,
                                      file=sys.stderr, leave=False)
        try:
            report = write_sunhours(db, scene, path, out, coarse,
                                    None if bar is None else (lambda done, total: bar.update(done - bar.n)))
        finally:
            if bar is not None:
                bar.close()
    click.echo(f"wrote {out}: {report.points} points, mean {report.mean_hours:.2f} h, max {report.max_hours:.2f} h "
               f"of direct sun ({report.stats.rays_per_point:.1f} rays a point, {report.seconds:.1f} s)")
