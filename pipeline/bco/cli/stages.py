"""The BCO(0) stage commands: explore, fit-inverse-model, infer-demo-actions, behavioral-clone,
evaluate. Each reads its inputs, calls its stage core, writes its outputs and prints them."""

from __future__ import annotations

from pathlib import Path

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import (
    DemoEpisodesOpt,
    EnvKwargsOpt,
    EnvOpt,
    ExpertSummaryOpt,
    WorkersOpt,
    acting_model,
    reference_for,
    score_line,
    write_model_and_metrics,
    wrote,
)
from bco.cli.options import beside, command_options, metrics_beside
from bco.cli.ui import info, progress_bar
from bco.envs import DEFAULT_ENV_ID, EnvSpec, parse_env_kwargs
from bco.errors import BcoError
from bco.models import ROLE_INVERSE_MODEL, check_model_fits
from bco.settings import (
    EXPLORE_AUTO,
    MANY,
    EvaluateSettings,
    ExploreSettings,
    InverseModelSettings,
    PolicySettings,
    ReferenceSettings,
)

CARTPOLE = layout.DATA / layout.domain_slug(DEFAULT_ENV_ID)


@app.command()
@command_options("explore")
def explore(
    env: EnvOpt = DEFAULT_ENV_ID,
    env_kwargs: EnvKwargsOpt = "",
    workers: WorkersOpt = 0,
    demos: Path | None = typer.Option(
        None,
        help="State-only demos (parquet) whose transitions --strategy auto scores its "
        "candidates by (their actions are never read) [default: data/<domain>/demos.parquet, "
        "with --strategy auto]",
    ),
    demo_episodes: DemoEpisodesOpt = 0,
    out: Path | None = typer.Option(
        None, help="Output parquet [default: data/<domain>/exploration.parquet]"
    ),
    *,
    explore: ExploreSettings,
    inverse_model: InverseModelSettings,
) -> None:
    """Run a random policy for --steps interactions (the pre-demonstration data): by default
    (--strategy auto) the candidate exploration that comes nearest the --demos' transitions,
    after probes of each; with --strategy fixed, uniform actions drawn each step (the paper's),
    held (--action-repeat) or colored (--noise-exponent).

    Example: bco explore --steps 5000 --demos data/cartpole/demos.parquet
    """
    from bco.stages.explore import explore as run
    from bco.stages.explore import planned_steps

    spec = EnvSpec(env, parse_env_kwargs(env_kwargs))
    outputs = io.Outputs(out or layout.domain_folder(env) / layout.EXPLORATION)
    described = spec.describe()  # an unknown environment is refused before the demos are sought
    planned = planned_steps(described, explore)
    if demos is None and explore.strategy == EXPLORE_AUTO:
        demos = layout.domain_folder(env) / layout.DEMOS
        if not demos.is_file():
            raise BcoError(
                f"--strategy auto scores its candidates by demo states: no {demos} (record "
                "demos first, pass --demos, or use --strategy fixed)"
            )
    d = io.read_demos(demos, demo_episodes) if demos is not None else None
    if d is not None and d.env.env_id != env:
        raise BcoError(f"{demos}: demos of {d.env.env_id}, not of --env {env}")
    with progress_bar(f"explore {env}", planned) as advance:
        transitions = run(
            spec,
            explore,
            demos=d,
            agent_features=inverse_model.agent_features,
            workers=workers,
            progress=advance,
        )
    with outputs.staged() as (tmp,):
        io.write_transitions(tmp, transitions)
    info(f"{len(transitions)} transitions in {transitions.n_episodes} episodes of {env}")
    if "chosen" in transitions.meta:
        info(f"chosen by coverage of the demos: {', '.join(transitions.meta['chosen'])}")
    wrote(*outputs.paths)


@app.command("fit-inverse-model")
@command_options("fit-inverse-model")
def fit_inverse_model(
    transitions: Path = typer.Option(
        CARTPOLE / layout.EXPLORATION, help="Exploration transitions (parquet)."
    ),
    out: Path = beside("transitions", layout.INVERSE_MODEL, "Model"),
    metrics_out: Path = metrics_beside("transitions", "inverse_model"),
    *,
    inverse_model: InverseModelSettings,
) -> None:
    """Fit the agent-specific inverse dynamics model M(a | s_t, s_t+1) on exploration data."""
    from bco.stages import bco0

    data = io.read_transitions(transitions)
    if data.env.action_space.is_discrete and inverse_model.std_head == "input":
        raise BcoError(
            f"{transitions}: --std-head input is for continuous actions; {data.env.env_id}'s "
            "are discrete, and their softmax already gives each transition its uncertainty "
            "(use --std-head fixed)"
        )
    outputs = io.Outputs(out, metrics_out)
    epochs = inverse_model.max_epochs * inverse_model.ensemble
    with progress_bar("fit inverse model", epochs) as advance:
        model, metrics = bco0.fit(
            data,
            inverse_model,
            data_sha256=io.file_sha256(transitions),
            progress=lambda *_: advance(1),
        )
    write_model_and_metrics(outputs, model, metrics)
    acc = metrics.get("val_accuracy")
    extra = f", validation accuracy {acc:.3f}" if acc is not None else ""
    arch = model.architecture.describe()
    info(f"inverse model {arch}: validation loss {metrics['val_loss']:.4f}{extra}")
    wrote(*outputs.paths)


@app.command("infer-demo-actions")
@command_options("infer-demo-actions")
def infer_demo_actions(
    demos: Path = typer.Option(CARTPOLE / layout.DEMOS, help="State-only demos (parquet)."),
    model: Path = beside("demos", layout.INVERSE_MODEL, "Inverse model"),
    iteration: int = typer.Option(
        0, help="BCO iteration recorded in the audit file.", min=0, max=MANY
    ),
    episodes: DemoEpisodesOpt = 0,
    agent_features: str | None = typer.Option(
        None, help="Expected agent-specific indices; refuse a model that uses others."
    ),
    out: Path = beside("demos", layout.INFERRED, "Audit file"),
) -> None:
    """Infer the demonstrator's missing actions with the inverse model (writes the audit file).

    --model may be an inverse model trained elsewhere (shared, `dvc get`); its metadata is checked
    against the demos (environment and kwargs, observation size, action space, agent-specific
    indices, normalisation) and a mismatch is refused, saying what differs.
    """
    from bco.stages.infer import infer_demo_actions as infer

    d = io.read_demos(demos, episodes)
    m = io.read_model(model, role=ROLE_INVERSE_MODEL)
    if agent_features is not None:
        expected = d.env.feature_indices(agent_features)
        if expected != m.input_indices:
            raise BcoError(
                f"{model}: the inverse model sees features {list(m.input_indices)}, "
                f"not the expected {list(expected)}"
            )
    outputs = io.Outputs(out)
    result = infer(
        d, m, model_sha256=io.file_sha256(model), iteration=iteration, demos_name=str(demos)
    )
    with outputs.staged() as (tmp,):
        io.write_inferred(tmp, result)
    if result.probs is None and result.std is not None:  # continuous: how unsure, not a 0/1
        spread = f"mean predicted std {result.uncertainty().mean():.3f} of the action range"
    else:
        spread = f"mean confidence {result.confidence.mean():.3f}"
    prior = result.meta.get("prior")
    if prior is not None:
        frequencies = ", ".join(f"{p:.3f}" for p in prior["actions"])
        spread += (
            f"; prior fitted to the demos [{frequencies}], error scale {prior['error_scale']:.2f}"
            f" (Student-t, {prior['degrees_of_freedom']:g} degrees of freedom)"
        )
    info(f"{len(result.actions)} actions inferred, {spread}")
    wrote(*outputs.paths)


@app.command("behavioral-clone")
@command_options("behavioral-clone")
def behavioral_clone(
    inferred: Path = typer.Option(
        CARTPOLE / layout.INFERRED, help="Inferred demo actions (the audit file)."
    ),
    out: Path = beside("inferred", layout.POLICY, "Policy"),
    metrics_out: Path = metrics_beside("inferred", "policy"),
    *,
    policy: PolicySettings,
) -> None:
    """Clone the policy pi(a | s) from the demo states and their inferred actions."""
    from bco.stages import bco0

    x = io.read_inferred(inferred)
    outputs = io.Outputs(out, metrics_out)
    with progress_bar("behavioral cloning", policy.max_epochs * policy.ensemble) as advance:
        model, metrics = bco0.clone(
            x, policy, data_sha256=io.file_sha256(inferred), progress=lambda *_: advance(1)
        )
    write_model_and_metrics(outputs, model, metrics)
    info(f"policy {model.architecture.describe()}: validation loss {metrics['val_loss']:.4f}")
    wrote(*outputs.paths)


@app.command()
@command_options("evaluate")
def evaluate(
    policy: Path = typer.Option(CARTPOLE / layout.POLICY, help="Policy to evaluate (safetensors)."),
    expert_summary: ExpertSummaryOpt = None,
    demos: Path | None = typer.Option(
        None,
        help="Demos whose recorded return is the reference, where the domain has no expert "
        "summary (scores: share of the demonstrator).",
    ),
    stochastic: bool = typer.Option(False, help="Sample actions instead of the mode."),
    workers: WorkersOpt = 0,
    out: Path = beside("policy", layout.RETURNS, "Per-episode returns"),
    metrics_out: Path = metrics_beside("policy", "evaluate", "Metrics JSON"),
    mcap_out: Path | None = typer.Option(
        None, help="Also log the episodes as MCAP (state, action, reward)."
    ),
    *,
    evaluate: EvaluateSettings,
    reference: ReferenceSettings,
) -> None:
    """Average return over many episodes and the normalised score: random = 0, and expert = 1
    (its expert.json) or, without an expert, the demonstrator = 1 (--demos, --demonstrator-return).
    Without either, the raw return beside a random policy's from the same start states."""
    from bco.stages.evaluate import evaluate as run

    model = acting_model(policy)
    shown = None if demos is None else io.read_demos(demos)
    if shown is not None:
        check_model_fits(model, shown.env, str(demos), f"policy {policy}")
    normaliser = reference_for(
        model.env,
        expert_summary,
        demos=shown,
        reference=reference,
        evaluation=evaluate,
        workers=workers,
        demos_first=True,
    )
    episodes = evaluate.episodes
    extra = () if mcap_out is None else (mcap_out,)
    outputs = io.Outputs(out, metrics_out, *extra)
    with progress_bar(f"evaluate {model.env.env_id}", episodes) as advance:
        table, result = run(
            model,
            evaluate,
            normaliser,
            deterministic=not stochastic,
            workers=workers,
            progress=advance,
        )
    labels = {} if normaliser is None else normaliser.labels(result.normalized_score)
    metrics = {**result.to_dict(), **labels, "policy_sha256": io.file_sha256(policy)}
    with outputs.staged() as tmps:
        io.write_returns(tmps[0], table)
        io.write_json(tmps[1], metrics)
        if mcap_out is not None:
            from bco.io.mcap import episodes_stream, write_mcap

            stream = episodes_stream(model.env, table.episodes)
            write_mcap(tmps[2], stream, policy, "bco evaluate")
    info(
        f"mean return {result.mean_return:.2f} +/- {result.stderr_return:.2f} over "
        f"{episodes} episodes; {score_line(result.normalized_score, labels, result.random_return)}"
    )
    wrote(*outputs.paths)
