"""`skypoint view DB --by FIELD [--screenshot OUT.png]`: inspect the points with PyVista."""
from __future__ import annotations

import click


@click.command(name="view")
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("--by", default="sky_lux", show_default=True,
              help="Field to colour by: sky_lux, sun_lux, indirect_lux, lux, elements_used, frame, nearest_distance, footprint.")
@click.option("--screenshot", default=None, type=click.Path(dir_okay=False),
              help="Render offscreen to this PNG instead of opening a window.")
@click.option("--colouring", default=None, help="Which colouring of the database (default: the latest).")
def command(db: str, by: str, screenshot: str | None, colouring: str | None) -> None:
    """Show the stored points coloured by one field, with a scalar bar and the camera path."""
    from skypoint.render.view import check_display, load_view_data, show

    if screenshot is None:
        check_display()  # before the database is read
    show(load_view_data(db, by, colouring), by, screenshot)
