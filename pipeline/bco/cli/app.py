"""The typer application and its command groups; the command modules register on them."""

from __future__ import annotations

import click
import typer
from typer.core import TyperGroup

from bco import __version__

# `bco --help` lists the commands in the order a user meets them: the experts and demos, the
# pipeline's stages, the baselines, the analysis, the params and the sweeps; any command not
# named here comes last, in the order it registered.
COMMAND_ORDER = (
    "expert",
    "demos",
    "explore",
    "fit-inverse-model",
    "infer-demo-actions",
    "behavioral-clone",
    "evaluate",
    "bco-alpha",
    "bc",
    "imitate",
    "score-inference",
    "audit",
    "report",
    "compare",
    "export",
    "check-params",
    "generate-dvc",
    "sweep",
)


class _InPipelineOrder(TyperGroup):
    def list_commands(self, ctx: click.Context) -> list[str]:
        names = super().list_commands(ctx)
        rank = {name: i for i, name in enumerate(COMMAND_ORDER)}
        return sorted(names, key=lambda name: rank.get(name, len(rank)))


app = typer.Typer(
    name="bco",
    cls=_InPipelineOrder,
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
