"""`skypoint sky` — not built yet (issue 3)."""
import click

from skypoint.errors import SkypointError


@click.command(name="sky", context_settings={"ignore_unknown_options": True})
@click.argument("args", nargs=-1, type=click.UNPROCESSED)
def command(args: tuple[str, ...]) -> None:
    """Not built yet (issue 3)."""
    raise SkypointError("'skypoint sky' is not built yet (issue 3)")
