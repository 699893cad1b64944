"""The typer application and its command groups; the command modules register on them."""

from __future__ import annotations

import typer

from bco import __version__

app = typer.Typer(
    name="bco",
    help="Behavioral Cloning from Observation: imitation from state-only demonstrations.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts hold literal [brackets]: "[default: beside --out]"
)
expert_app = typer.Typer(help="Train and inspect the experts that produce demonstrations.")
app.add_typer(expert_app, name="expert")
demos_app = typer.Typer(
    help="Record expert demos (no subcommand), or import state-only demos (`import`).",
    invoke_without_command=True,
)
app.add_typer(demos_app, name="demos")


@app.callback(invoke_without_command=True)
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version."),
) -> None:
    if version:
        typer.echo(f"bco {__version__}")
        raise typer.Exit()
