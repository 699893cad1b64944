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
from bco.settings import MANY, EvaluateSettings, ImportDemosSettings, ReferenceSettings
from bco.types import DemoActions, Demos, ExpertReference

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


def imported_demos(
    source: str | Path, env: EnvInfo, settings: ImportDemosSettings
) -> tuple[Demos, DemoActions | None]:
    """Demos (and their withheld actions, where the file has them) from a dataset recorded
    elsewhere, in any format `bco demos import` reads."""
    from bco.io.datasets import read_recording
    from bco.stages.demos import demos_from_recording

    recording = read_recording(source, env, settings)
    return demos_from_recording(
        env,
        recording.episodes,
        obs_indices=settings.obs_indices,
        source=str(source),
        meta=recording.meta,
    )


def write_model_and_metrics(outputs: io.Outputs, model: Model, metrics: dict[str, Any]) -> None:
    """A trained model and its metrics JSON: both written, or neither."""
    with outputs.staged() as (model_tmp, metrics_tmp):
        io.write_model(model_tmp, model)
        io.write_json(metrics_tmp, metrics)


def expert_reference(env: EnvInfo, path: Path | None) -> ExpertReference:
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


def demonstrator_mean_return(demos: Demos) -> float | None:
    """The demonstrator's mean episode return a demo file records: its rewards (imported
    demos), or the expert's returns (recorded demos)."""
    for key in ("demonstrator_mean_return", "expert_mean_return"):
        if isinstance(demos.meta.get(key), int | float):
            return float(demos.meta[key])
    return None


def reference_for(
    env: EnvInfo,
    expert_summary: Path | None,
    *,
    demos: Demos | None,
    reference: ReferenceSettings,
    evaluation: EvaluateSettings,
    workers: int,
    demos_first: bool,
) -> ExpertReference | None:
    """What scores are normalised by (`reference.against`): the expert summary (given, or the
    domain's committed one), or the demonstrator's return (--demonstrator-return, or the demos'
    own) against a random policy measured on the evaluation's start states. `auto` takes a given
    summary first, then the demonstrator where `demos_first` (evaluate --demos), then the
    committed summary; None where there is nothing to normalise by (raw returns only)."""
    from bco.stages.evaluate import demonstrator_reference

    against, given = reference.against, reference.demonstrator_return
    if against == "expert" or (against == "auto" and expert_summary is not None):
        return expert_reference(env, expert_summary)
    recorded = None if demos is None else demonstrator_mean_return(demos)
    demonstrated = given if given is not None else recorded
    default = layout.expert_summary(env.env_id)
    prefer_demos = given is not None or (demos_first and recorded is not None)
    if against == "auto" and not prefer_demos and default.is_file():
        return expert_reference(env, default)
    if demonstrated is None:
        return None
    return demonstrator_reference(env, demonstrated, evaluation, workers=workers)


def score_line(score: float | None, labels: dict[str, Any], random_return: float | None) -> str:
    """How a score reads on the terminal: which reference it is normalised by."""
    if score is None:
        return f"no expert or demonstrator return to normalise by (random: {random_return:.2f})"
    if labels.get("reference"):
        return f"share of the demonstrator's return {score:.3f}"
    return f"normalized score {score:.3f}"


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
