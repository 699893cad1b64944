"""Commands that bring demonstrations in and data out: `demos` (record from an expert),
`demos import` (state-only demos from MCAP) and `export` (MCAP, imitation, Minari)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import io, layout
from bco.cli.app import app, demos_app
from bco.cli.common import EnvKwargsOpt, EnvOpt, WorkersOpt, acting_model, wrote
from bco.cli.options import command_options
from bco.cli.ui import info, progress_bar
from bco.envs import DEFAULT_ENV_ID, EnvSpec, parse_env_kwargs
from bco.errors import BcoError
from bco.io.interop import ExportFormat
from bco.models import ROLE_EXPERT
from bco.settings import DemosSettings


@demos_app.callback(invoke_without_command=True)
@command_options("demos")
def demos(
    ctx: typer.Context,
    expert: Path | None = typer.Option(
        None, help="Expert policy [default: data/experts/<domain>/policy.safetensors]"
    ),
    env: str = typer.Option(DEFAULT_ENV_ID, help="Environment, to find the default expert."),
    workers: WorkersOpt = 0,
    out: Path | None = typer.Option(
        None, help="State-only demos [default: data/<domain>/demos.parquet]"
    ),
    actions_out: Path | None = typer.Option(
        None, help="Withheld true actions [default: beside --out, demo_actions.withheld.parquet]"
    ),
    *,
    demos: DemosSettings,
) -> None:
    """Record expert trajectories as state-only demos; true actions go to a withheld file.

    `bco demos import FILE.mcap` reads state-only demos recorded elsewhere instead.
    """
    if ctx.invoked_subcommand is not None:
        return
    from bco.stages.demos import record_demos

    expert_path = expert or layout.expert_policy(env)
    model = acting_model(expert_path)
    if model.role != ROLE_EXPERT:
        raise BcoError(f"{expert_path}: expected an expert, found a {model.role}")
    out = out or layout.domain_folder(model.env.env_id) / layout.DEMOS
    outputs = io.Outputs(out, actions_out or out.parent / layout.WITHHELD_ACTIONS)
    with progress_bar("demos", demos.episodes) as advance:
        d, a = record_demos(model, demos, workers=workers, progress=advance)
    d.meta["expert_sha256"] = io.file_sha256(expert_path)
    with outputs.staged() as (demos_tmp, actions_tmp):
        io.write_demos(demos_tmp, d)
        io.write_demo_actions(actions_tmp, a)
    info(
        f"{d.n_episodes} demonstrations, {len(a.actions)} transitions, "
        f"expert mean return {d.meta['expert_mean_return']:.1f}"
    )
    wrote(*outputs.paths)


@demos_app.command("import")
def demos_import(
    mcap_file: Annotated[Path, typer.Argument(help="MCAP file with JSON-encoded messages.")],
    env: EnvOpt = DEFAULT_ENV_ID,
    env_kwargs: EnvKwargsOpt = "",
    topic: str = typer.Option("/state", help="Topic whose messages hold the states."),
    fields: str = typer.Option(
        "state",
        help="Comma-separated message fields that form the state, in order "
        "(numbers or lists; dotted paths for nested fields).",
    ),
    episode_field: str = typer.Option(
        "episode", help="Field numbering the episodes; '' to split by --split-gap."
    ),
    split_gap: float = typer.Option(
        0.0, help="Without an episode field: a new episode after this many seconds.", min=0.0
    ),
    out: Path | None = typer.Option(
        None, help="State-only demos [default: data/<domain>/demos.parquet]"
    ),
) -> None:
    """Import state-only demonstrations from MCAP into the demos parquet (no actions needed).

    Example: bco demos import run.mcap --env Reacher-v5 --topic /arm --fields joints,target
    """
    from bco.io.mcap import read_demos_mcap

    info_env = EnvSpec(env, parse_env_kwargs(env_kwargs)).describe()
    names = [f.strip() for f in fields.split(",") if f.strip()]
    if not names:
        raise BcoError("--fields names no message field; give the fields that form the state")
    if not episode_field and split_gap <= 0:
        raise BcoError("without --episode-field, give --split-gap (seconds) to split episodes")
    d = read_demos_mcap(mcap_file, info_env, topic, names, episode_field or None, split_gap or None)
    outputs = io.Outputs(out or layout.domain_folder(env) / layout.DEMOS)
    with outputs.staged() as (tmp,):
        io.write_demos(tmp, d)
    info(f"{d.n_episodes} demonstrations, {len(d.obs)} states from {mcap_file}:{topic}")
    wrote(*outputs.paths)


@app.command("export")
def export(
    source: Annotated[
        Path,
        typer.Argument(help="Exploration transitions, demos, or inferred-actions (audit) parquet."),
    ],
    to: ExportFormat = typer.Option("mcap", "--to", help="The format."),
    out: Path | None = typer.Option(
        None,
        help="Output: the .mcap or .parquet file, or Minari's datasets folder "
        "[default: beside the source; minari: ~/.minari/datasets]",
    ),
    dataset_id: str | None = typer.Option(
        None, help="Minari dataset id [default: bco/<domain>-<file>-v0]"
    ),
) -> None:
    """Export for other tools: MCAP (Foxglove), `imitation` trajectories, a Minari dataset.

    MCAP takes any of the three files (demos: states only); imitation and Minari need actions,
    so they take exploration transitions or an audit file (demo states + inferred actions).
    """
    from bco.io.interop import export as run

    written, summary = run(source, to, out, dataset_id)
    info(summary)
    wrote(written)
