"""`skypoint render` — not built yet (issue 7)."""
import click

from skypoint.errors import SkypointError


@click.command(name="render", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 7)."""
    raise SkypointError("'skypoint render' is not built yet (issue 7)")
