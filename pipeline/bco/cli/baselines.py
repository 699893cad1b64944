"""The baselines' commands: `bc` (true actions) and `imitate gail|gaifo|fem`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import io, layout
from bco.cli.app import app
from bco.cli.common import (
    DemoEpisodesOpt,
    ExpertSummaryOpt,
    expert_reference,
    write_model_and_metrics,
    wrote,
)
from bco.cli.options import beside, command_options, metrics_beside
from bco.cli.ui import info, progress_bar
from bco.envs import DEFAULT_ENV_ID
from bco.io import config
from bco.models import Architecture, TrainConfig
from bco.settings import AdversarialSettings, PolicySettings

DemosOpt = Annotated[Path, typer.Option(help="Demos (parquet).")]
DEFAULT_DEMOS = layout.domain_folder(DEFAULT_ENV_ID) / layout.DEMOS


@app.command()
@command_options("bc")
def bc(
    demos: DemosOpt = DEFAULT_DEMOS,
    true_actions: Path = beside("demos", layout.WITHHELD_ACTIONS, "Withheld true actions"),
    episodes: DemoEpisodesOpt = 0,
    out: Path = beside("demos", f"bc/{layout.POLICY}", "Policy"),
    metrics_out: Path = metrics_beside("demos", "bc"),
    *,
    policy: PolicySettings,
) -> None:
    """Baseline BC: the same policy class as BCO's, cloned from the demonstrator's TRUE actions.

    Unlike BCO it reads the withheld actions, and it needs no environment interaction.
    """
    from bco.baselines.bc import behavioral_cloning_baseline

    d = io.read_demos(demos, episodes)
    a = io.read_demo_actions(true_actions)
    arch, cfg, seed = Architecture.of(policy), TrainConfig.of(policy), policy.seed
    outputs = io.Outputs(out, metrics_out)
    with progress_bar("BC (true actions)", cfg.max_epochs * arch.ensemble) as advance:
        model, metrics = behavioral_cloning_baseline(
            d,
            a,
            arch=arch,
            config=cfg,
            seed=seed,
            data_sha256=io.file_sha256(true_actions),
            progress=lambda *_: advance(1),
        )
    write_model_and_metrics(outputs, model, metrics)
    info(f"BC policy {arch.describe()} on {metrics['samples']} true-action transitions")
    wrote(*outputs.paths)


GeneratorOpt = Annotated[
    str | None,
    typer.Option(
        help="TRPO settings, FILE:KEY [default: params.yaml:domains.<d>.expert.hyperparams]"
    ),
]


@app.command()
@command_options("imitate")
def imitate(
    method: Annotated[str, typer.Argument(help="gail (s,a), gaifo (s,s', state-only) or fem.")],
    demos: DemosOpt = DEFAULT_DEMOS,
    true_actions: Path = beside("demos", layout.WITHHELD_ACTIONS, "Withheld true actions"),
    episodes: DemoEpisodesOpt = 0,
    generator: GeneratorOpt = None,
    expert_summary: ExpertSummaryOpt = None,
    out: Path | None = typer.Option(
        None, help="Policy [default: <folder>/<method>/policy.safetensors]"
    ),
    metrics_out: Path | None = typer.Option(
        None, help="Metrics [default: <folder>/metrics/<method>.json]"
    ),
    *,
    adversarial: AdversarialSettings,
) -> None:
    """Baselines GAIL, GAIfO and FEM: learn a reward from the demos, optimise it with TRPO.

    Every generator step is a post-demonstration interaction. Writes the final policy, metrics
    and the learning curve (<metrics>.curve.json: score against interactions, for Figure 3).
    """
    from bco.baselines.adversarial import NEEDS_ACTIONS, AdversarialRun, train_adversarial

    method = method.lower()
    d = io.read_demos(demos, episodes)
    settings = AdversarialRun.of(method, adversarial, d.env.obs_dim)
    slug = layout.domain_slug(d.env.env_id)
    hyper = config.resolve_block(generator or f"{layout.PARAMS}:domains.{slug}.expert.hyperparams")
    true = None
    if NEEDS_ACTIONS[method]:
        true = io.read_demo_actions(true_actions)
    reference = expert_reference(d.env, expert_summary)
    metrics_out = metrics_out or layout.metrics_file(demos.parent, method)
    outputs = io.Outputs(
        out or layout.method_policy(demos.parent, method),
        metrics_out,
        layout.curve_file(metrics_out),
    )
    with progress_bar(f"{method} {d.env.env_id}", adversarial.timesteps) as advance:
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
