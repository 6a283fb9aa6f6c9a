"""`skypoint points` — not built yet (issue 5)."""
import click

from skypoint.errors import SkypointError


@click.command(name="points", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 5)."""
    raise SkypointError("'skypoint points' is not built yet (issue 5)")
