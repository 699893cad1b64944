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

try:  # typer >= 0.26 vendors click and raises its own copies of click's exceptions
    from typer._click import exceptions as typer_click
except ImportError:  # pragma: no cover - older typer: plain click
    typer_click = click.exceptions  # type: ignore[assignment]

# The command modules register their commands on the app when imported, in this order.
from bco import io
from bco.cli import (  # noqa: F401
    analysis,
    baselines,
    data,
    experts,
    improve,
    params,
    stages,
    sweep,
)
from bco.cli.app import app
from bco.errors import BcoError

__all__ = ["app", "main"]


# typer 0.29 raises the exceptions of its own vendored click; plain click's are caught too,
# for other typer releases and for click code typer calls.
_USAGE_ERRORS = (typer_click.UsageError, click.exceptions.UsageError)
_CLICK_ERRORS = (typer_click.ClickException, click.exceptions.ClickException)
_ABORT = getattr(typer_click, "Abort", click.exceptions.Abort)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _usage_line(exc: typer_click.UsageError | click.exceptions.UsageError) -> str:
    """`error: <what is wrong> (see 'bco <command> --help')`."""
    command = exc.ctx.command_path if exc.ctx is not None else "bco"
    return f"error: {_one_line(exc.format_message())} (see '{command} --help')"


def main(argv: list[str] | None = None) -> None:
    """Entry point: every user error becomes one `error:` line on stderr and exit status 2."""
    try:
        with io.reading_inputs():
            code = app(args=argv, prog_name="bco", standalone_mode=False)
        # Outside standalone mode typer 0.29 returns Ctrl-C (130) and ctx.exit codes instead of
        # raising them.
        if isinstance(code, int) and code != 0:
            if code == 130:
                typer.echo("aborted", err=True)
            sys.exit(code)
    except BcoError as exc:
        if os.environ.get("BCO_DEBUG"):
            raise
        _fail(f"error: {_one_line(str(exc))}")
    except typer_click.NoArgsIsHelpError as exc:
        typer.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
        sys.exit(0)
    except _USAGE_ERRORS as exc:
        _fail(_usage_line(exc))
    except _CLICK_ERRORS as exc:
        _fail(f"error: {_one_line(exc.format_message())}", exc.exit_code or 2)
    except MemoryError:
        _fail("error: out of memory; use fewer steps, episodes or smaller models")
    except OSError as exc:
        if os.environ.get("BCO_DEBUG"):
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        _fail(f"error: {where}{exc.strerror or exc}")
    except (click.exceptions.Abort, _ABORT, KeyboardInterrupt):
        typer.echo("aborted", err=True)
        sys.exit(130)


def _fail(line: str, code: int = 2) -> None:
    typer.echo(line, err=True)
    sys.exit(code)
