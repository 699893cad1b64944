"""`bco expert train`: TRPO experts from params.yaml (not part of `dvc repro`: commit them)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import config, io, layout
from bco.cli.app import expert_app
from bco.cli.common import (
    option,
    wrote,
)
from bco.cli.ui import info
from bco.errors import BcoError
from bco.experts import ExpertSettings
from bco.limits import MANY, SEED_MAX


@expert_app.command("train")
def expert_train(
    domain: Annotated[str, typer.Argument(help="Domain name in params.yaml (cartpole, ...).")],
    params: Annotated[Path, typer.Option(help="Params file holding the domain.")] = layout.PARAMS,
    seed: Annotated[
        int | None, typer.Option(help="Training seed [default: from params]", min=0, max=SEED_MAX)
    ] = None,
    eval_episodes: Annotated[
        int, option(ExpertSettings, "eval_episodes", min=1, max=MANY)
    ] = ExpertSettings.eval_episodes,
    out: Annotated[
        Path | None, typer.Option(help="Folder [default: data/experts/<domain>]")
    ] = None,
) -> None:
    """Train an expert with TRPO and rl-zoo3's settings from params.yaml (minutes to hours).

    Writes policy.safetensors and expert.json (deterministic expert return and random return
    over --eval-episodes episodes, learning curve). Not part of `dvc repro`: commit the result.
    """
    from bco.experts import train_expert

    dom = config.domain(config.load_params(params), domain)
    expert_cfg = dom.get("expert")
    if not expert_cfg:
        raise BcoError(f"{params}: domain {domain!r} has no 'expert' section")
    stop = expert_cfg.get("stop_at_return")
    settings = ExpertSettings(
        seed=int(expert_cfg.get("seed", 0)) if seed is None else seed,
        eval_episodes=eval_episodes,
        stop_at_return=None if stop is None else float(stop),
        checkpoint_every=int(float(expert_cfg.get("checkpoint_every", 0))),
    )
    out = out or layout.expert_folder(domain)
    outputs = io.Outputs(out / layout.EXPERT_POLICY, out / layout.EXPERT_SUMMARY)
    checkpoint = io.check_output(out / layout.EXPERT_CHECKPOINT)
    model, summary = train_expert(
        config.env_spec(dom), dict(expert_cfg["hyperparams"]), settings, log=info,
        on_checkpoint=lambda m: io.write_model(checkpoint, m),
    )  # fmt: skip
    with outputs.staged() as (policy_tmp, summary_tmp):
        io.write_model(policy_tmp, model)
        io.write_json(summary_tmp, summary)
    info(
        f"expert return {summary['expert_return']:.2f}, random {summary['random_return']:.2f} "
        f"after {summary['train_timesteps']} steps ({summary['train_seconds']} s)"
    )
    wrote(*outputs.paths)
