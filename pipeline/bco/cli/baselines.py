"""The baselines' commands: `bc` (true actions) and `imitate gail|gaifo|fem`."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from bco import config, io, layout
from bco.baselines.adversarial import AdversarialSettings
from bco.cli.app import app
from bco.cli.common import (
    LEARNING_RATE,
    DemoEpisodesOpt,
    ExpertSummaryOpt,
    SeedOpt,
    Training,
    architecture,
    doc,
    finite,
    option,
    reference_for,
    training_options,
    write_model_and_metrics,
    wrote,
)
from bco.cli.ui import info, progress_bar
from bco.envs import parse_indices
from bco.limits import BIG, MANY

A = AdversarialSettings
DemosOpt = Annotated[Path, typer.Option(help="Demos (parquet).")]
DEFAULT_DEMOS = layout.DATA / "cartpole" / layout.DEMOS
WithheldOpt = Annotated[
    Path | None,
    typer.Option(help="Withheld true actions [default: beside the demos]"),
]


@app.command()
@training_options()
def bc(
    demos: DemosOpt = DEFAULT_DEMOS,
    true_actions: WithheldOpt = None,
    episodes: DemoEpisodesOpt = 0,
    out: Annotated[
        Path | None, typer.Option(help="Policy [default: <folder>/bc/policy.safetensors]")
    ] = None,
    metrics_out: Annotated[
        Path | None, typer.Option(help="Training metrics [default: <folder>/metrics/bc.json]")
    ] = None,
    *,
    training: Training,
) -> None:
    """Baseline BC: the same policy class as BCO's, cloned from the demonstrator's TRUE actions.

    Unlike BCO it reads the withheld actions, and it needs no environment interaction.
    """
    from bco.baselines.bc import behavioral_cloning_baseline

    true_actions = true_actions or demos.parent / layout.WITHHELD_ACTIONS
    d = io.read_demos(demos)
    if episodes:
        d = d.first_episodes(episodes, str(demos))
    a = io.read_demo_actions(true_actions)
    arch, cfg, seed = training.arch, training.config, training.seed
    outputs = io.Outputs(
        out or layout.method_policy(demos.parent, "bc"),
        metrics_out or layout.metrics_file(demos.parent, "bc"),
    )
    with progress_bar("BC (true actions)", cfg.max_epochs) as advance:
        model, metrics = behavioral_cloning_baseline(
            d, a, arch=arch, config=cfg, seed=seed, data_sha256=io.file_sha256(true_actions),
            progress=lambda *_: advance(1),
        )  # fmt: skip
    write_model_and_metrics(outputs, model, metrics)
    info(f"BC policy {arch.describe()} on {metrics['samples']} true-action transitions")
    wrote(*outputs.paths)


MethodArg = Annotated[str, typer.Argument(help=doc(A, "method"))]
GeneratorOpt = Annotated[
    str | None,
    typer.Option(
        help="TRPO settings, FILE:KEY [default: params.yaml:domains.<d>.expert.hyperparams]"
    ),
]
TimestepsOpt = Annotated[int, option(A, "timesteps", min=1, max=BIG)]
EvalEveryOpt = Annotated[int, option(A, "eval_every", min=1, max=BIG)]
EvalEpisodesOpt = Annotated[int, option(A, "eval_episodes", min=1, max=MANY)]
DiscHiddenOpt = Annotated[str, option(A, "disc_hidden")]
DiscLrOpt = Annotated[float, option(A, "disc_lr", callback=LEARNING_RATE)]
DiscEpochsOpt = Annotated[int, option(A, "disc_epochs", min=1, max=MANY)]
FemDecayOpt = Annotated[float, option(A, "fem_decay", callback=finite(0, 1, open_high=True))]
RewardSignOpt = Annotated[str, option(A, "reward_sign")]
RewardFeaturesOpt = Annotated[
    str, typer.Option(help="Observation indices the reward sees, e.g. 0-26; 'all'.")
]


@app.command()
def imitate(
    method: MethodArg,
    demos: DemosOpt = DEFAULT_DEMOS,
    true_actions: WithheldOpt = None,
    episodes: DemoEpisodesOpt = 0,
    generator: GeneratorOpt = None,
    timesteps: TimestepsOpt = A.timesteps,
    eval_every: EvalEveryOpt = A.eval_every,
    eval_episodes: EvalEpisodesOpt = A.eval_episodes,
    disc_hidden: DiscHiddenOpt = ",".join(map(str, A.disc_hidden)),
    disc_lr: DiscLrOpt = A.disc_lr,
    disc_epochs: DiscEpochsOpt = A.disc_epochs,
    fem_decay: FemDecayOpt = A.fem_decay,
    reward_sign: RewardSignOpt = A.reward_sign,
    reward_features: RewardFeaturesOpt = "all",
    expert_summary: ExpertSummaryOpt = None,
    seed: SeedOpt = A.seed,
    out: Annotated[
        Path | None, typer.Option(help="Policy [default: <folder>/<method>/policy.safetensors]")
    ] = None,
    metrics_out: Annotated[
        Path | None, typer.Option(help="Metrics [default: <folder>/metrics/<method>.json]")
    ] = None,
) -> None:
    """Baselines GAIL, GAIfO and FEM: learn a reward from the demos, optimise it with TRPO.

    Every generator step is a post-demonstration interaction. Writes the final policy, metrics
    and the learning curve (<metrics>.curve.json: score against interactions, for Figure 3).
    """
    from bco.baselines.adversarial import NEEDS_ACTIONS, train_adversarial

    method = method.lower()
    settings = AdversarialSettings(
        method=method, timesteps=timesteps, eval_every=eval_every, eval_episodes=eval_episodes,
        seed=seed, disc_hidden=architecture(disc_hidden, "tanh").hidden, disc_lr=disc_lr,
        disc_epochs=disc_epochs, fem_decay=fem_decay, reward_sign=reward_sign,
    )  # fmt: skip
    d = io.read_demos(demos)
    if episodes:
        d = d.first_episodes(episodes, str(demos))
    if reward_features.strip().lower() != "all":
        indices = parse_indices(reward_features, d.env.obs_dim)
        settings = dataclasses.replace(settings, reward_features=indices)
    slug = layout.domain_slug(d.env.env_id)
    hyper = config.resolve_block(generator or f"{layout.PARAMS}:domains.{slug}.expert.hyperparams")
    true = None
    if NEEDS_ACTIONS[method]:
        true = io.read_demo_actions(true_actions or demos.parent / layout.WITHHELD_ACTIONS)
    reference = reference_for(d.env, expert_summary)
    metrics_out = metrics_out or layout.metrics_file(demos.parent, method)
    outputs = io.Outputs(
        out or layout.method_policy(demos.parent, method), metrics_out,
        layout.curve_file(metrics_out),
    )  # fmt: skip
    with progress_bar(f"{method} {d.env.env_id}", timesteps) as advance:
        done = [0]

        def step_to(n: int) -> None:
            advance(n - done[0])
            done[0] = n

        model, result = train_adversarial(
            settings, d, true, hyperparams=hyper, reference=reference, log=info, progress=step_to
        )
    with outputs.staged() as (policy_tmp, metrics_tmp, curve_tmp):
        io.write_model(policy_tmp, model)
        io.write_json(metrics_tmp, result.metrics)
        io.write_json(curve_tmp, {"curve": result.curve})
    m = result.metrics
    info(
        f"{method}: {m['post_demo_interactions']:,} post-demo interactions, last curve score "
        f"{m['final_curve_score']:.3f} ({m['train_seconds']} s)"
    )
    wrote(*outputs.paths)
