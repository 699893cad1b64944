"""The `bco` command line: thin typer commands that read, call one core, write and print.

Each command reads its inputs through `bco.io`, calls a stage (or baseline, or analysis) core,
writes its outputs atomically and prints the paths it wrote. Input problems end in a one-line
`error:` message and exit status 2 (set BCO_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import os
import sys

import click
import typer

# The command modules register their commands on the app when imported, in this order.
from bco.cli import (  # noqa: F401
    analysis,
    baselines,
    data,
    experts,
    improve,
    stages,
)
from bco.cli.app import app
from bco.errors import BcoError

__all__ = ["app", "main"]


def main(argv: list[str] | None = None) -> None:
    """Entry point: user errors become one line on stderr and exit status 2."""
    try:
        app(args=argv, prog_name="bco", standalone_mode=False)
    except BcoError as exc:
        if os.environ.get("BCO_DEBUG"):
            raise
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except click.exceptions.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        sys.exit(130)
