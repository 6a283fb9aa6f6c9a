"""The ``skypoint`` command: a thin layer over the library.

Each subcommand lives in ``skypoint.cli.commands.<name>`` and only parses its
arguments and calls library functions. Errors print one line on stderr naming
the file and the problem and exit with status 2 (1 for an unexpected failure);
``--debug`` shows the traceback instead.
"""
from __future__ import annotations

import importlib
import os
import sys
import warnings

import click

from skypoint import __version__

#: subcommand name -> module under skypoint.cli.commands (attribute ``command``)
COMMANDS: dict[str, str] = {
    "sample": "sample",
    "sky": "sky",
    "illuminance": "illuminance",
    "preprocess": "preprocess",
    "info": "info",
    "points": "points",
    "play": "play",
    "export": "export",
    "render": "render",
    "view": "view",
    "path": "path",
    "visibility": "visibility",
    "relight": "relight",
    "sunhours": "sunhours",
}


class LazyGroup(click.Group):
    """Imports a subcommand's module only when it is run or listed, so that
    ``skypoint sky`` never loads moderngl or open3d."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module = importlib.import_module(f"skypoint.cli.commands.{COMMANDS[name]}")
        return module.command


def _debug_requested(argv: list[str]) -> bool:
    return "--debug" in argv or os.environ.get("SKYPOINT_DEBUG", "") not in ("", "0")


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="skypoint")
@click.option("--debug", is_flag=True, help="Show full tracebacks instead of one-line errors.")
def cli(debug: bool) -> None:
    """skypoint: city meshes lit by the sun and the whole sky, as a point database played back fast."""


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``skypoint`` console script."""
    from skypoint.errors import SkypointError

    argv = list(sys.argv[1:] if argv is None else argv)
    debug = _debug_requested(argv)
    warnings.formatwarning = lambda msg, cat, *a, **k: f"skypoint: warning: {msg}\n"
    try:
        cli.main(args=argv, prog_name="skypoint", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.ClickException as exc:  # usage errors: click's own one line
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        click.echo("skypoint: interrupted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        click.echo("skypoint: interrupted", err=True)
        sys.exit(130)
    except SkypointError as exc:
        if debug:
            raise
        click.echo(f"skypoint: error: {_one_line(exc)}", err=True)
        sys.exit(2)
    except Exception as exc:  # an unexpected failure: still one line unless --debug
        if debug:
            raise
        click.echo(f"skypoint: error: {type(exc).__name__}: {_one_line(exc)} (run with --debug for the traceback)", err=True)
        sys.exit(1)


if __name__ == "__main__":
    main()
