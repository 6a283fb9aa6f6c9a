"""`skypoint points DB --out OUT.npz|OUT.ply|OUT.las|OUT.laz`: export a database's points (world coordinates)."""
from __future__ import annotations

import click


@click.command(name="points")
@click.argument("db_file", type=click.Path(dir_okay=False))
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="OUT.npz (every field), OUT.ply (double positions, normals, sRGB colours, per-point values) or "
                   "OUT.las / OUT.laz (LAS 1.4 with the CRS), all in the scene's world coordinates.")
@click.option("--colouring", default=None, help="Colouring key (default: the latest complete one).")
def command(db_file: str, out: str, colouring: str | None) -> None:
    """Export the points of a database."""
    from skypoint.db import open_database
    from skypoint.preprocess.export_points import export_points

    import warnings

    with open_database(db_file, "r") as db:
        n = export_points(db, out, colouring)
        done, frames, running = db.frames_done, db.n_frames, db.being_written
    if running or done < frames:
        why = "a preprocess is still writing it" if running else "its preprocess did not finish; rerun it to finish"
        warnings.warn(f"{db_file}: {done} of {frames} frames committed ({why}); {out} holds those frames' points only")
    click.echo(f"wrote {out}: {n} points")
