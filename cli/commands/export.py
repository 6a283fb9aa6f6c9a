"""`skypoint export` — not built yet (issue 6)."""
import click

from skypoint.errors import SkypointError


@click.command(name="export", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 6)."""
    raise SkypointError("'skypoint export' is not built yet (issue 6)")
