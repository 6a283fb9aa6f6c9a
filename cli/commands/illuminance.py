"""`skypoint illuminance` — not built yet (issue 4)."""
import click

from skypoint.errors import SkypointError


@click.command(name="illuminance", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 4)."""
    raise SkypointError("'skypoint illuminance' is not built yet (issue 4)")
