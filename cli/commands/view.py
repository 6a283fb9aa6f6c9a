"""`skypoint view` — not built yet (issue 6)."""
import click

from skypoint.errors import SkypointError


@click.command(name="view", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 6)."""
    raise SkypointError("'skypoint view' is not built yet (issue 6)")
