"""What every command shares: the option declarations (defaults and help taken from the settings
dataclasses, so each default is declared once), parsing helpers and the `wrote` lines."""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import itertools
import math
import textwrap
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.limits import (
    ALPHA_MAX,
    BATCH_MAX,
    LR_MAX,
    MANY,
    SEED_MAX,
    WORKERS_MAX,
)
from bco.models import (
    INPUT_STATE,
    ROLES_THAT_ACT,
    Architecture,
    Model,
    TrainConfig,
    check_model_fits,
)
from bco.types import ExpertReference


@functools.cache
def _field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass (the string literal under each field)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for field, doc in itertools.pairwise(body):
        if (
            isinstance(field, ast.AnnAssign)
            and isinstance(field.target, ast.Name)
            and isinstance(doc, ast.Expr)
            and isinstance(doc.value, ast.Constant)
            and isinstance(doc.value.value, str)
        ):
            docs[field.target.id] = " ".join(doc.value.value.split())
    return docs


def doc(cls: type, name: str) -> str:
    """The help text of a settings field: its docstring in the dataclass."""
    if name not in {f.name for f in dataclasses.fields(cls)}:
        raise AttributeError(f"{cls.__name__} has no field {name!r}")
    return _field_docs(cls)[name]


def option(cls: type, name: str, *flags: str, **extra: Any) -> Any:
    """A typer option documented by a settings field's docstring."""
    return typer.Option(*flags, help=doc(cls, name), **extra)


def finite(
    low: float | None = None, high: float | None = None, *, open_low: bool = False,
    open_high: bool = False,
) -> Callable[[float | None], float | None]:  # fmt: skip
    """An option callback refusing NaN, infinities and values outside the given bounds."""

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        if not math.isfinite(value):
            raise typer.BadParameter(f"{value} is not a finite number")
        if low is not None and (value < low or (open_low and value == low)):
            raise typer.BadParameter(f"{value} must be {'>' if open_low else '>='} {low:g}")
        if high is not None and (value > high or (open_high and value == high)):
            raise typer.BadParameter(f"{value} must be {'<' if open_high else '<='} {high:g}")
        return value

    return check


EnvOpt = Annotated[str, typer.Option("--env", help="Gymnasium environment id.")]
EnvKwargsOpt = Annotated[
    str, typer.Option("--env-kwargs", help="Extra gymnasium.make kwargs as a JSON object.")
]
SeedOpt = Annotated[
    int, typer.Option(help="Random seed; same seed and inputs, same bytes.", min=0, max=SEED_MAX)
]
WorkersOpt = Annotated[
    int,
    typer.Option(help="Worker processes for rollouts; 0 = one per core.", min=0, max=WORKERS_MAX),
]
HiddenOpt = Annotated[
    str, typer.Option(help="Hidden layer sizes, comma-separated; 'linear' for a linear model.")
]
ActivationOpt = Annotated[str, typer.Option(help="leaky_relu, relu or tanh.")]
LEARNING_RATE = finite(0, LR_MAX, open_low=True)
ALPHA = finite(0, ALPHA_MAX, open_low=True)
LrOpt = Annotated[float, option(TrainConfig, "learning_rate", "--lr", callback=LEARNING_RATE)]
BatchOpt = Annotated[int, option(TrainConfig, "batch_size", min=1, max=BATCH_MAX)]
EpochsOpt = Annotated[int, option(TrainConfig, "max_epochs", min=1, max=MANY)]
PatienceOpt = Annotated[int, option(TrainConfig, "patience", min=1, max=MANY)]
ValOpt = Annotated[
    float, option(TrainConfig, "val_fraction", callback=finite(0, 1, open_low=True, open_high=True))
]
WeightingOpt = Annotated[
    str,
    typer.Option(
        help="How each inferred label counts in cloning: none (the paper's), its confidence, or "
        "drop the --drop-fraction most uncertain."
    ),
]
DropFractionOpt = Annotated[
    float, typer.Option(help="Share of labels --weighting drop leaves out.", min=0.0, max=0.99)
]
DemoEpisodesOpt = Annotated[
    int, typer.Option(help="Use the first N demo trajectories; 0 = all of them.", min=0, max=MANY)
]

ExpertSummaryOpt = Annotated[
    Path | None,
    typer.Option(help="Expert and random returns [default: data/experts/<domain>/expert.json]"),
]

DEFAULT_HIDDEN = Architecture().describe()  # "linear"
DEFAULT_ACTIVATION = Architecture().activation
TRAIN = TrainConfig()


def architecture(hidden: str, activation: str) -> Architecture:
    """An Architecture from --hidden (sizes like 8,8, or 'linear') and --activation."""
    return Architecture.parse(hidden, activation)


@dataclass(frozen=True)
class Training:
    """What the shared training options (`training_options`) ask for."""

    arch: Architecture
    config: TrainConfig
    seed: int


_TRAINING_OPTIONS = (
    ("hidden", HiddenOpt, DEFAULT_HIDDEN),
    ("activation", ActivationOpt, DEFAULT_ACTIVATION),
    ("lr", LrOpt, TRAIN.learning_rate),
    ("batch_size", BatchOpt, TRAIN.batch_size),
    ("max_epochs", EpochsOpt, TRAIN.max_epochs),
    ("patience", PatienceOpt, TRAIN.patience),
    ("val_fraction", ValOpt, TRAIN.val_fraction),
    ("seed", SeedOpt, 0),
)


def training_options(*, patience: str = "patience") -> Callable[[Callable], Callable]:
    """Give a command the shared training options (--hidden, --activation, --lr, --batch-size,
    --max-epochs, --patience, --val-fraction, --seed) and pass them to it as `training`.

    typer reads a command's options from its signature and has no option groups; this declares
    the group once instead of in every training command. `patience` renames that option (BCO
    (alpha) calls it --policy-patience, beside its refits' own patience)."""

    def decorate(command: Callable) -> Callable:
        hints = typing.get_type_hints(command, include_extras=True)
        own = [
            p.replace(annotation=hints[p.name], kind=inspect.Parameter.POSITIONAL_OR_KEYWORD)
            for p in inspect.signature(command).parameters.values()
            if p.name != "training"
        ]
        names = {name: (patience if name == "patience" else name) for name, *_ in _TRAINING_OPTIONS}
        shared = [
            inspect.Parameter(names[name], inspect.Parameter.POSITIONAL_OR_KEYWORD,
                              default=default, annotation=kind)
            for name, kind, default in _TRAINING_OPTIONS
        ]  # fmt: skip

        @functools.wraps(command)
        def run(**values: Any) -> Any:
            picked = {name: values.pop(names[name]) for name, *_ in _TRAINING_OPTIONS}
            training = Training(
                arch=architecture(picked["hidden"], picked["activation"]),
                config=train_config(picked["lr"], picked["batch_size"], picked["max_epochs"],
                                    picked["patience"], picked["val_fraction"]),
                seed=picked["seed"],
            )  # fmt: skip
            return command(**values, training=training)

        params = [*own, *shared]
        run.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        del run.__wrapped__  # typer must read the signature above, not the command's
        return run

    return decorate


def train_config(lr: float, batch: int, epochs: int, patience: int, val: float) -> TrainConfig:
    return TrainConfig(
        learning_rate=lr, batch_size=batch, max_epochs=epochs, patience=patience, val_fraction=val
    )


def write_model_and_metrics(outputs: io.Outputs, model: Model, metrics: dict[str, Any]) -> None:
    """A trained model and its metrics JSON: both written, or neither."""
    with outputs.staged() as (model_tmp, metrics_tmp):
        io.write_model(model_tmp, model)
        io.write_json(metrics_tmp, metrics)


def reference_for(env: EnvInfo, path: Path | None) -> ExpertReference:
    """The expert summary for `env` (default: the domain's committed one), refusing one that was
    measured on another environment."""
    path = path or layout.expert_summary(env.env_id)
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
