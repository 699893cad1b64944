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
from bco import io
from bco.cli import (  # noqa: F401
    analysis,
    baselines,
    bco_alpha,
    data,
    experts,
    params,
    stages,
    sweep,
)
from bco.cli.app import app
from bco.errors import BcoError
from bco.threads import fixed_threads

__all__ = ["app", "main"]


# typer 0.29 raises the exceptions of its own vendored click, whose public base is
# typer.TyperException; a usage error is one that carries the command's context. Plain click's
# are caught too, for click code typer calls.
_ABORT = (click.exceptions.Abort, typer.Abort, KeyboardInterrupt)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _is_usage_error(exc: Exception) -> bool:
    return isinstance(exc, click.exceptions.UsageError) or hasattr(exc, "ctx")


def _usage_line(exc: Exception) -> str:
    """`error: <what is wrong> (see 'bco <command> --help')`."""
    ctx = getattr(exc, "ctx", None)
    command = ctx.command_path if ctx is not None else "bco"
    message = _one_line(exc.format_message()).replace("Value error, ", "")
    return f"error: {message} (see '{command} --help')"  # type: ignore[attr-defined]


def main(argv: list[str] | None = None) -> None:
    """Entry point: every user error becomes one `error:` line on stderr and exit status 2."""
    try:
        with io.reading_inputs(), fixed_threads():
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
    except (typer.TyperException, click.exceptions.ClickException) as exc:
        # A group called bare ("bco demos") asks for its help: print it, as --help does.
        if type(exc).__name__ == "NoArgsIsHelpError":
            ctx = getattr(exc, "ctx", None)
            typer.echo(ctx.get_help() if ctx is not None else exc.format_message())
            sys.exit(0)
        if _is_usage_error(exc):
            _fail(_usage_line(exc))
        _fail(f"error: {_one_line(exc.format_message())}", exc.exit_code or 2)
    except MemoryError:
        _fail("error: out of memory; use fewer steps, episodes or smaller models")
    except OSError as exc:
        if os.environ.get("BCO_DEBUG"):
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        _fail(f"error: {where}{exc.strerror or exc}")
    except _ABORT:
        typer.echo("aborted", err=True)
        sys.exit(130)


def _fail(line: str, code: int = 2) -> None:
    typer.echo(line, err=True)
    sys.exit(code)
