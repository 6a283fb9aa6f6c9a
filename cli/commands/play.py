"""`skypoint play` — not built yet (issue 6)."""
import click

from skypoint.errors import SkypointError


@click.command(name="play", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 6)."""
    raise SkypointError("'skypoint play' is not built yet (issue 6)")
