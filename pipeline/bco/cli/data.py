"""Commands that bring demonstrations in and data out: `demos` (record from an expert),
`demos import` (demos recorded elsewhere, in any common format) and `export` (MCAP,
imitation, Minari, ONNX)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bco import io, layout
from bco.cli.app import app, demos_app
from bco.cli.common import EnvKwargsOpt, EnvOpt, WorkersOpt, acting_model, imported_demos, wrote
from bco.cli.options import command_options
from bco.cli.ui import info, progress_bar
from bco.envs import DEFAULT_ENV_ID, EnvSpec, parse_env_kwargs
from bco.errors import BcoError
from bco.io.interop import ExportFormat
from bco.models import ROLE_EXPERT
from bco.settings import DemosSettings, ImportDemosSettings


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

    `bco demos import FILE` reads demos recorded elsewhere instead.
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
@command_options("demos import")
def demos_import(
    source: Annotated[
        str,
        typer.Argument(
            help="Demo file or folder (MCAP, LeRobot, Minari folder or id, D4RL HDF5, "
            "imitation npz/parquet/folder, stable-baselines npz, parquet or CSV)."
        ),
    ],
    env: EnvOpt = DEFAULT_ENV_ID,
    env_kwargs: EnvKwargsOpt = "",
    out: Path | None = typer.Option(
        None, help="State-only demos [default: data/<domain>/demos.parquet]"
    ),
    actions_out: Path | None = typer.Option(
        None,
        help="Withheld true actions, where the file has them "
        "[default: beside --out, demo_actions.withheld.parquet]",
    ),
    *,
    import_demos: ImportDemosSettings,
) -> None:
    """Import demonstrations recorded elsewhere: states into the demos parquet; actions, where
    the file has them, into the withheld file (audits and BC only); rewards as the
    demonstrator's return.

    Examples: bco demos import rollouts.npz --env CartPole-v1;
    bco demos import expert.hdf5 --env Reacher-v5 --obs-indices 0-9;
    bco demos import run.mcap --env Reacher-v5 --topic /arm --fields joints,target
    """
    info_env = EnvSpec(env, parse_env_kwargs(env_kwargs)).describe()
    out = out or layout.domain_folder(env) / layout.DEMOS
    actions_path = actions_out or out.parent / layout.WITHHELD_ACTIONS
    d, a = imported_demos(source, info_env, import_demos)
    outputs = io.Outputs(out, *(() if a is None else (actions_path,)))
    with outputs.staged() as tmps:
        io.write_demos(tmps[0], d)
        if a is not None:
            io.write_demo_actions(tmps[1], a)
    has_return = "demonstrator_mean_return" in d.meta
    found = [w for w, has in (("actions", a is not None), ("rewards", has_return)) if has]
    kept = f"; {' and '.join(found)} kept" if found else "; no actions or rewards in the file"
    info(
        f"{d.n_episodes} demonstrations, {len(d.obs)} states from {source} "
        f"({d.meta['format']}){kept}"
    )
    wrote(*outputs.paths)


@app.command("export")
def export(
    source: Annotated[
        Path,
        typer.Argument(
            help="Exploration transitions, demos, or inferred-actions (audit) parquet; or a "
            "policy (safetensors) for --to onnx."
        ),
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
    """Export for other tools: MCAP (Foxglove), `imitation` trajectories, a Minari dataset; a
    policy as ONNX (input `state`, output `action`, normalisation inside the graph).

    MCAP takes any of the three files (demos: states only); imitation and Minari need actions,
    so they take exploration transitions or an audit file (demo states + inferred actions).
    Example: bco export data/cartpole/policy.safetensors --to onnx
    """
    from bco.io.interop import export as run

    written, summary = run(source, to, out, dataset_id)
    info(summary)
    wrote(written)
