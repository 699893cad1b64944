"""What every command shares: the options that are not settings (paths, workers, the
environment), the checks of models and expert summaries, and the `wrote` lines. Settings
options come from their models (bco.cli.options)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.models import INPUT_STATE, ROLES_THAT_ACT, Model, check_model_fits
from bco.settings import MANY
from bco.types import ExpertReference

EnvOpt = Annotated[str, typer.Option("--env", help="Gymnasium environment id.")]
EnvKwargsOpt = Annotated[
    str, typer.Option("--env-kwargs", help="Extra gymnasium.make kwargs as a JSON object.")
]
WorkersOpt = Annotated[
    int, typer.Option(help="Worker processes for rollouts; 0 = one per core.", min=0, max=1024)
]
DemoEpisodesOpt = Annotated[
    int, typer.Option(help="Use the first N demo trajectories; 0 = all of them.", min=0, max=MANY)
]
ExpertSummaryOpt = Annotated[
    Path | None,
    typer.Option(help="Expert and random returns [default: data/experts/<domain>/expert.json]"),
]


def write_model_and_metrics(outputs: io.Outputs, model: Model, metrics: dict[str, Any]) -> None:
    """A trained model and its metrics JSON: both written, or neither."""
    with outputs.staged() as (model_tmp, metrics_tmp):
        io.write_model(model_tmp, model)
        io.write_json(metrics_tmp, metrics)


def reference_for(env: EnvInfo, path: Path | None) -> ExpertReference:
    """The expert summary for `env` (default: the domain's committed one), refusing one that was
    measured on another environment."""
    if path is None:
        path = layout.expert_summary(env.env_id)
        if not path.is_file():
            raise BcoError(
                f"{path}: no expert summary at the default path, which is relative to the "
                f"current folder (run from the repository root, or pass --expert-summary)"
            )
    reference = io.read_reference(path)
    if reference.env_id is not None and reference.env_id != env.env_id:
        raise BcoError(
            f"{path}: an expert summary of {reference.env_id}, but the policy acts in "
            f"{env.env_id}; pass that environment's expert.json as --expert-summary"
        )
    return reference


def acting_model(path: Path) -> Model:
    """A policy or expert from `path`, its header checked against the environment gymnasium
    builds for it (a header claiming other spaces would act wrongly, not fail)."""
    model = io.read_model(path, role=ROLES_THAT_ACT)
    if model.input_kind != INPUT_STATE:
        raise BcoError(f"{path}: a {model.role} that does not read states cannot act")
    check_model_fits(model, model.env.spec.describe(), f"{model.env.env_id} as built", str(path))
    return model


def wrote(*paths: Path) -> None:
    """Print the paths a command wrote (stdout: the command's result)."""
    for p in paths:
        typer.echo(f"wrote {p}")
