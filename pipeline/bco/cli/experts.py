"""`bco expert train`: TRPO experts from params.yaml (not part of `dvc repro`: commit them)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from bco import io, layout
from bco.cli.app import expert_app
from bco.cli.common import wrote
from bco.cli.options import command_options
from bco.cli.ui import info
from bco.flags import Flags
from bco.io import config
from bco.settings import ExpertSettings

OVERRIDES = (Flags("expert", ExpertSettings, ("seed", "eval_episodes"), in_pipeline=False),)


@expert_app.command("train")
@command_options("expert train", OVERRIDES, overrides=True)
def expert_train(
    domain: Annotated[str, typer.Argument(help="Domain name in params.yaml (cartpole, ...).")],
    params: Path = typer.Option(layout.PARAMS, help="Params file holding the domain."),
    out: Path | None = typer.Option(None, help="Folder [default: data/experts/<domain>]"),
    *,
    expert: dict[str, Any],
) -> None:
    """Train an expert with TRPO and rl-zoo3's settings from params.yaml (minutes to hours).

    Writes policy.safetensors and expert.json (deterministic expert return and random return
    over --eval-episodes episodes, learning curve). Not part of `dvc repro`: commit the result.
    """
    from bco.experts import train_expert

    dom = config.settings_for(params, domain)
    settings = dom.expert.model_copy(update=expert)
    out = out or layout.expert_folder(domain)
    outputs = io.Outputs(out / layout.EXPERT_POLICY, out / layout.EXPERT_SUMMARY)
    checkpoint = io.check_output(out / layout.EXPERT_CHECKPOINT)
    model, summary = train_expert(
        dom.env_spec(),
        dict(settings.hyperparams),
        settings,
        log=info,
        on_checkpoint=lambda m: io.write_model(checkpoint, m),
    )
    with outputs.staged() as (policy_tmp, summary_tmp):
        io.write_model(policy_tmp, model)
        io.write_json(summary_tmp, summary)
    info(
        f"expert return {summary['expert_return']:.2f}, random {summary['random_return']:.2f} "
        f"after {summary['train_timesteps']} steps ({summary['train_seconds']} s)"
    )
    wrote(*outputs.paths)
