"""The `bco` command line: one thin command per stage around the stage's core function.

Each command reads its inputs through `bco.artifacts`, calls the core, writes its outputs
atomically and prints the paths it wrote. Input problems end in a one-line `error:` message and
exit status 2 (set BCO_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path
from typing import Annotated

import click
import typer

from bco import __version__, artifacts, config
from bco.envs import DEFAULT_ENV_ID, EnvSpec, domain_slug, parse_env_kwargs, parse_indices
from bco.errors import BcoError
from bco.models import Architecture, TrainConfig
from bco.ui import info, progress_bar

app = typer.Typer(
    name="bco",
    help="Behavioral Cloning from Observation: imitation from state-only demonstrations.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
expert_app = typer.Typer(help="Train and inspect the experts that produce demonstrations.")
app.add_typer(expert_app, name="expert")

DATA = Path("data")

# Shared option declarations, so every command spells them the same way.
EnvOpt = Annotated[str, typer.Option("--env", help="Gymnasium environment id.")]
EnvKwargsOpt = Annotated[
    str, typer.Option("--env-kwargs", help="Extra gymnasium.make kwargs as a JSON object.")
]
SeedOpt = Annotated[int, typer.Option(help="Random seed; same seed and inputs, same bytes.")]
WorkersOpt = Annotated[int, typer.Option(help="Worker processes for rollouts; 0 = one per core.")]
HiddenOpt = Annotated[
    str, typer.Option(help="Hidden layer sizes, comma-separated; 'linear' for a linear model.")
]
ActivationOpt = Annotated[str, typer.Option(help="leaky_relu, relu or tanh.")]
LrOpt = Annotated[float, typer.Option("--lr", help="Adam learning rate.")]
BatchOpt = Annotated[int, typer.Option(help="Minibatch size.")]
EpochsOpt = Annotated[int, typer.Option(help="Upper bound on training epochs.")]
PatienceOpt = Annotated[
    int, typer.Option(help="Stop after this many epochs without a better validation loss.")
]
ValOpt = Annotated[float, typer.Option(help="Share of the data held out for early stopping.")]
DemoEpisodesOpt = Annotated[
    int, typer.Option(help="Use the first N demo trajectories; 0 = all of them.")
]


def _arch(hidden: str, activation: str) -> Architecture:
    text = hidden.strip().lower()
    if text in ("", "linear", "none"):
        return Architecture((), activation)
    try:
        sizes = tuple(int(h) for h in text.split(","))
    except ValueError:
        raise BcoError(f"--hidden must be sizes like 8,8 or 'linear', got {hidden!r}") from None
    return Architecture(sizes, activation)


def _train_config(lr: float, batch: int, epochs: int, patience: int, val: float) -> TrainConfig:
    return TrainConfig(
        learning_rate=lr, batch_size=batch, max_epochs=epochs, patience=patience, val_fraction=val
    )


def _wrote(*paths: Path) -> None:
    for p in paths:
        typer.echo(f"wrote {p}")


# --------------------------------------------------------------------------- explore


@app.command()
def explore(
    env: EnvOpt = DEFAULT_ENV_ID,
    env_kwargs: EnvKwargsOpt = "",
    steps: Annotated[int, typer.Option(help="Number of environment interactions, |I_pre|.")] = 1000,
    seed: SeedOpt = 0,
    workers: WorkersOpt = 0,
    out: Annotated[
        Path | None,
        typer.Option(help="Output parquet [default: data/<domain>/exploration.parquet]"),
    ] = None,
) -> None:
    """Run a uniformly random policy for --steps interactions (the pre-demonstration data).

    Example: bco explore --steps 5000
    """
    from bco.explore import explore as run

    spec = EnvSpec(env, parse_env_kwargs(env_kwargs))
    out = out or DATA / domain_slug(env) / "exploration.parquet"
    with progress_bar(f"explore {env}", steps) as advance:
        transitions = run(spec, steps, seed, workers, advance)
    artifacts.write_transitions(out, transitions)
    n_eps = len(set(transitions.episode_index.tolist()))
    info(f"{len(transitions)} transitions in {n_eps} episodes of {env}")
    _wrote(out)


# --------------------------------------------------------------------------- demos


demos_app = typer.Typer(
    help="Record expert demos (no subcommand), or import state-only demos (`import`).",
    invoke_without_command=True,
)
app.add_typer(demos_app, name="demos")


@demos_app.callback(invoke_without_command=True)
def demos(
    ctx: typer.Context,
    expert: Annotated[
        Path | None,
        typer.Option(help="Expert policy [default: data/experts/<domain>/policy.safetensors]"),
    ] = None,
    env: Annotated[
        str, typer.Option(help="Environment, to find the default expert.")
    ] = DEFAULT_ENV_ID,
    episodes: Annotated[int, typer.Option(help="Number of demonstrated trajectories.")] = 10,
    max_transitions: Annotated[
        int | None, typer.Option(help="Keep only the first N transitions of each trajectory.")
    ] = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = 0,
    out: Annotated[
        Path | None, typer.Option(help="State-only demos [default: data/<domain>/demos.parquet]")
    ] = None,
    actions_out: Annotated[
        Path | None,
        typer.Option(
            help="Withheld true actions [default: beside --out, demo_actions.withheld.parquet]"
        ),
    ] = None,
) -> None:
    """Record expert trajectories as state-only demos; true actions go to a withheld file.

    `bco demos import FILE.mcap` reads state-only demos recorded elsewhere instead.
    """
    if ctx.invoked_subcommand is not None:
        return
    from bco.demos import record_demos

    slug = domain_slug(env)
    expert_path = expert or DATA / "experts" / slug / "policy.safetensors"
    model = artifacts.read_model(expert_path, role="expert")
    out = out or DATA / domain_slug(model.env.env_id) / "demos.parquet"
    actions_out = actions_out or out.parent / "demo_actions.withheld.parquet"
    with progress_bar("demos", episodes) as advance:
        d, a = record_demos(model, episodes, seed, max_transitions, workers, advance)
    d.meta["expert_sha256"] = artifacts.file_sha256(expert_path)
    artifacts.write_demos(out, d)
    artifacts.write_demo_actions(actions_out, a)
    info(
        f"{d.n_episodes} demonstrations, {len(a.actions)} transitions, "
        f"expert mean return {d.meta['expert_mean_return']:.1f}"
    )
    _wrote(out, actions_out)


@demos_app.command("import")
def demos_import(
    mcap_file: Annotated[Path, typer.Argument(help="MCAP file with JSON-encoded messages.")],
    env: EnvOpt = DEFAULT_ENV_ID,
    env_kwargs: EnvKwargsOpt = "",
    topic: Annotated[str, typer.Option(help="Topic whose messages hold the states.")] = "/state",
    fields: Annotated[
        str,
        typer.Option(
            help="Comma-separated message fields that form the state, in order "
            "(numbers or lists; dotted paths for nested fields)."
        ),
    ] = "state",
    episode_field: Annotated[
        str, typer.Option(help="Field numbering the episodes; '' to split by --split-gap.")
    ] = "episode",
    split_gap: Annotated[
        float, typer.Option(help="Without an episode field: a new episode after this many seconds.")
    ] = 0.0,
    out: Annotated[
        Path | None, typer.Option(help="State-only demos [default: data/<domain>/demos.parquet]")
    ] = None,
) -> None:
    """Import state-only demonstrations from MCAP into the demos parquet (no actions needed).

    Example: bco demos import run.mcap --env Reacher-v5 --topic /arm --fields joints,target
    """
    from bco.mcap_io import read_demos_mcap

    info_env = EnvSpec(env, parse_env_kwargs(env_kwargs)).describe()
    names = [f.strip() for f in fields.split(",") if f.strip()]
    if not episode_field and split_gap <= 0:
        raise BcoError("without --episode-field, give --split-gap (seconds) to split episodes")
    d = read_demos_mcap(mcap_file, info_env, topic, names, episode_field or None, split_gap or None)
    out = out or DATA / domain_slug(env) / "demos.parquet"
    artifacts.write_demos(out, d)
    info(f"{d.n_episodes} demonstrations, {len(d.obs)} states from {mcap_file}:{topic}")
    _wrote(out)


@app.command("export")
def export(
    source: Annotated[
        Path,
        typer.Argument(help="Exploration transitions, demos, or inferred-actions (audit) parquet."),
    ],
    to: Annotated[str, typer.Option("--to", help="mcap, imitation or minari.")] = "mcap",
    out: Annotated[
        Path | None,
        typer.Option(
            help="Output: the .mcap or .parquet file, or Minari's datasets folder "
            "[default: beside the source; minari: ~/.minari/datasets]"
        ),
    ] = None,
    dataset_id: Annotated[
        str | None, typer.Option(help="Minari dataset id [default: bco/<domain>-<file>-v0]")
    ] = None,
) -> None:
    """Export for other tools: MCAP (Foxglove), `imitation` trajectories, a Minari dataset.

    MCAP takes any of the three files (demos: states only); imitation and Minari need actions,
    so they take exploration transitions or an audit file (demo states + inferred actions).
    """
    if to not in ("mcap", "imitation", "minari"):
        raise BcoError(f"--to must be mcap, imitation or minari, not {to!r}")
    if to == "mcap":
        from bco.mcap_io import stream_of, write_mcap

        stream = stream_of(source)
        out = out or source.with_suffix(".mcap")
        write_mcap(out, stream, str(source))
        info(f"{len(stream.states)} states of {stream.env.env_id} (dt {stream.env.dt} s)")
        _wrote(out)
        return
    from bco.interop import trajectories_of, write_imitation, write_minari

    env, trajectories = trajectories_of(source)
    if to == "imitation":
        out = out or source.with_name(source.stem + ".imitation.parquet")
        write_imitation(out, trajectories)
    else:
        name = dataset_id or f"bco/{domain_slug(env.env_id)}-{source.stem.replace('_', '-')}-v0"
        root = out or Path(
            os.environ.get("MINARI_DATASETS_PATH", Path.home() / ".minari" / "datasets")
        )
        out = write_minari(root, name, env, trajectories)
    info(f"{len(trajectories)} trajectories of {env.env_id} as {to}")
    _wrote(out)


# --------------------------------------------------------------------------- inverse model


@app.command("fit-inverse-model")
def fit_inverse_model(
    transitions: Annotated[Path, typer.Option(help="Exploration transitions (parquet).")] = DATA
    / "cartpole"
    / "exploration.parquet",
    agent_features: Annotated[
        str, typer.Option(help="Agent-specific observation indices (0,1,6-7) or 'all'.")
    ] = "all",
    hidden: HiddenOpt = "linear",
    activation: ActivationOpt = "leaky_relu",
    lr: LrOpt = 1e-2,
    batch_size: BatchOpt = 64,
    max_epochs: EpochsOpt = 500,
    patience: PatienceOpt = 20,
    val_fraction: ValOpt = 0.3,
    seed: SeedOpt = 0,
    out: Annotated[
        Path | None,
        typer.Option(help="Model [default: beside --transitions, inverse_model.safetensors]"),
    ] = None,
    metrics_out: Annotated[
        Path | None,
        typer.Option(help="Training metrics JSON [default: <folder>/metrics/inverse_model.json]"),
    ] = None,
) -> None:
    """Fit the agent-specific inverse dynamics model M(a | s_t, s_t+1) on exploration data."""
    from bco.inverse_model import fit_inverse_model as fit

    data = artifacts.read_transitions(transitions)
    indices = parse_indices(agent_features, data.env.obs_dim)
    arch = _arch(hidden, activation)
    cfg = _train_config(lr, batch_size, max_epochs, patience, val_fraction)
    with progress_bar("fit inverse model", max_epochs) as advance:
        model, metrics = fit(
            data,
            indices,
            arch,
            cfg,
            seed,
            artifacts.file_sha256(transitions),
            progress=lambda *_: advance(1),
        )
    out = out or transitions.parent / "inverse_model.safetensors"
    metrics_out = metrics_out or transitions.parent / "metrics" / "inverse_model.json"
    artifacts.write_model(out, model)
    artifacts.write_json(metrics_out, metrics)
    acc = metrics.get("val_accuracy")
    extra = f", validation accuracy {acc:.3f}" if acc is not None else ""
    info(f"inverse model {arch.describe()}: validation loss {metrics['val_loss']:.4f}{extra}")
    _wrote(out, metrics_out)


# --------------------------------------------------------------------------- inference


@app.command("infer-demo-actions")
def infer_demo_actions(
    demos: Annotated[Path, typer.Option(help="State-only demos (parquet).")] = DATA
    / "cartpole"
    / "demos.parquet",
    model: Annotated[
        Path | None,
        typer.Option(help="Inverse model [default: beside --demos, inverse_model.safetensors]"),
    ] = None,
    iteration: Annotated[int, typer.Option(help="BCO iteration recorded in the audit file.")] = 0,
    episodes: DemoEpisodesOpt = 0,
    agent_features: Annotated[
        str | None,
        typer.Option(help="Expected agent-specific indices; refuse a model that uses others."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="Audit file [default: beside --demos, inferred_actions.parquet]"),
    ] = None,
) -> None:
    """Infer the demonstrator's missing actions with the inverse model (writes the audit file).

    --model may be an inverse model trained elsewhere (shared, `dvc get`); its metadata is checked
    against the demos (environment and kwargs, observation size, action space, agent-specific
    indices, normalisation) and a mismatch is refused, saying what differs.
    """
    from bco.infer import infer_demo_actions as infer

    model = model or demos.parent / "inverse_model.safetensors"
    d = artifacts.read_demos(demos)
    if episodes:
        d = d.first_episodes(episodes, str(demos))
    m = artifacts.read_model(model, role="inverse_model")
    if agent_features is not None:
        expected = parse_indices(agent_features, d.env.obs_dim)
        if expected != m.input_indices:
            raise BcoError(
                f"{model}: the inverse model sees features {list(m.input_indices)}, "
                f"not the expected {list(expected)}"
            )
    result = infer(d, m, artifacts.file_sha256(model), iteration, str(demos))
    out = out or demos.parent / "inferred_actions.parquet"
    artifacts.write_inferred(out, result)
    info(f"{len(result.actions)} actions inferred, mean confidence {result.confidence.mean():.3f}")
    _wrote(out)


@app.command("score-inference")
def score_inference(
    inferred: Annotated[Path, typer.Option(help="Inferred actions (the audit file).")] = DATA
    / "cartpole"
    / "inferred_actions.parquet",
    true_actions: Annotated[
        Path | None,
        typer.Option(help="Withheld true actions [default: beside, demo_actions.withheld.parquet]"),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Metrics JSON [default: <folder>/metrics/inference.json]")
    ] = None,
) -> None:
    """Audit: compare inferred actions with the withheld true ones (never used for learning)."""
    from bco.audit import score_inferred_actions

    true_actions = true_actions or inferred.parent / "demo_actions.withheld.parquet"
    metrics = score_inferred_actions(
        artifacts.read_inferred(inferred), artifacts.read_demo_actions(true_actions)
    )
    out = out or inferred.parent / "metrics" / "inference.json"
    artifacts.write_json(out, metrics)
    if "accuracy" in metrics:
        info(f"inferred actions match the true ones in {metrics['accuracy']:.1%} of transitions")
    else:
        info(f"inferred actions: mean absolute error {metrics['mae']:.4f}")
    _wrote(out)


@app.command()
def audit(
    inferred: Annotated[Path, typer.Argument(help="An inferred-actions (audit) parquet file.")],
    true_actions: Annotated[
        Path | None,
        typer.Option(
            help="Withheld true actions [default: the nearest demo_actions.withheld.parquet "
            "in the file's folder or above it]"
        ),
    ] = None,
    without_true_actions: Annotated[
        bool, typer.Option("--without-true-actions", help="Do not look for true actions.")
    ] = False,
    least: Annotated[int, typer.Option(help="How many least confident transitions to list.")] = 10,
    out: Annotated[
        Path | None, typer.Option(help="JSON report [default: audits/<path of the file>.json]")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option(help="PNG figure [default: beside the JSON report]")
    ] = None,
) -> None:
    """Audit inferred demo actions: confidence, least confident transitions, per-episode summary,
    and accuracy or error against the withheld true actions where they exist.

    Example: bco audit data/mountaincar/bco_alpha/a0.01-d10/inferred/iteration-039.parquet
    """
    from rich.console import Console
    from rich.table import Table

    from bco.audit import audit_inferred_actions
    from bco.plots import audit_figure

    console = Console()  # the report is this command's output: stdout, unlike progress messages

    x = artifacts.read_inferred(inferred)
    if true_actions is None and not without_true_actions:
        true_actions = _nearest(inferred.parent, "demo_actions.withheld.parquet")
    truth = artifacts.read_demo_actions(true_actions) if true_actions else None
    report = audit_inferred_actions(x, truth, least)
    report["inferred_file"] = str(inferred)
    report["true_actions_file"] = str(true_actions) if true_actions else None

    summary = Table(title=f"{inferred} ({x.env.env_id}, iteration {x.bco_iteration})")
    for column in ("transitions", "mean confidence", "5% quantile", "median", "score"):
        summary.add_column(column)
    conf = report["confidence"]
    score = report.get("score", {})
    if "accuracy" in score:
        shown = f"accuracy {score['accuracy']:.1%}"
    elif "mae" in score:
        shown = "MAE per dim " + ", ".join(f"{v:.4f}" for v in score["mae_per_dim"])
    else:
        shown = "no true actions"
    summary.add_row(
        str(report["transitions"]),
        f"{conf['mean']:.3f}",
        f"{conf['quantiles']['0.05']:.3f}",
        f"{conf['quantiles']['0.5']:.3f}",
        shown,
    )
    lows = Table(title=f"{least} least confident transitions")
    keys = ["episode_index", "frame_index", "inferred_action", "confidence"]
    keys += ["true_action"] if truth is not None else []
    for k in keys:
        lows.add_column(k)
    for row in report["least_confident"]:
        lows.add_row(*(f"{row[k]:.3f}" if k == "confidence" else str(row[k]) for k in keys))
    per_episode = Table(title="per episode")
    ep_keys = list(report["episodes"][0]) if report["episodes"] else []
    for k in ep_keys:
        per_episode.add_column(k)
    for row in report["episodes"]:
        per_episode.add_row(*(f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()))
    for table in (summary, lows, per_episode):
        console.print(table)

    relative = inferred.with_suffix("")
    if relative.parts and relative.parts[0] == "data":
        relative = Path(*relative.parts[1:])
    out = out or Path("audits") / relative.with_suffix(".json")
    plot = plot or out.with_suffix(".png")
    artifacts.write_json(out, report)
    audit_figure(report, plot)
    _wrote(out, plot)


def _nearest(folder: Path, name: str, levels: int = 4) -> Path | None:
    """The file `name` in `folder` or one of its first `levels` parents, if any."""
    for candidate in [folder, *list(folder.resolve().parents)[:levels]]:
        if (candidate / name).is_file():
            return candidate / name
    return None


# --------------------------------------------------------------------------- behavioral cloning


@app.command("behavioral-clone")
def behavioral_clone(
    inferred: Annotated[Path, typer.Option(help="Inferred demo actions (the audit file).")] = DATA
    / "cartpole"
    / "inferred_actions.parquet",
    hidden: HiddenOpt = "linear",
    activation: ActivationOpt = "leaky_relu",
    lr: LrOpt = 1e-2,
    batch_size: BatchOpt = 64,
    max_epochs: EpochsOpt = 500,
    patience: PatienceOpt = 20,
    val_fraction: ValOpt = 0.3,
    seed: SeedOpt = 0,
    out: Annotated[
        Path | None, typer.Option(help="Policy [default: beside --inferred, policy.safetensors]")
    ] = None,
    metrics_out: Annotated[
        Path | None, typer.Option(help="Training metrics [default: <folder>/metrics/policy.json]")
    ] = None,
) -> None:
    """Clone the policy pi(a | s) from the demo states and their inferred actions."""
    from bco.clone import behavioral_clone as clone

    x = artifacts.read_inferred(inferred)
    arch = _arch(hidden, activation)
    cfg = _train_config(lr, batch_size, max_epochs, patience, val_fraction)
    with progress_bar("behavioral cloning", max_epochs) as advance:
        model, metrics = clone(
            x.env,
            x.obs,
            x.actions,
            arch,
            cfg,
            seed,
            artifacts.file_sha256(inferred),
            progress=lambda *_: advance(1),
        )
    out = out or inferred.parent / "policy.safetensors"
    metrics_out = metrics_out or inferred.parent / "metrics" / "policy.json"
    artifacts.write_model(out, model)
    artifacts.write_json(metrics_out, metrics)
    info(f"policy {arch.describe()}: validation loss {metrics['val_loss']:.4f}")
    _wrote(out, metrics_out)


@app.command()
def bc(
    demos: Annotated[Path, typer.Option(help="State-only demos (parquet).")] = DATA
    / "cartpole"
    / "demos.parquet",
    true_actions: Annotated[
        Path | None,
        typer.Option(help="Withheld true actions [default: beside, demo_actions.withheld.parquet]"),
    ] = None,
    episodes: DemoEpisodesOpt = 0,
    hidden: HiddenOpt = "linear",
    activation: ActivationOpt = "leaky_relu",
    lr: LrOpt = 1e-2,
    batch_size: BatchOpt = 64,
    max_epochs: EpochsOpt = 500,
    patience: PatienceOpt = 20,
    val_fraction: ValOpt = 0.3,
    seed: SeedOpt = 0,
    out: Annotated[
        Path | None, typer.Option(help="Policy [default: <folder>/bc/policy.safetensors]")
    ] = None,
    metrics_out: Annotated[
        Path | None, typer.Option(help="Training metrics [default: <folder>/metrics/bc.json]")
    ] = None,
) -> None:
    """Baseline BC: the same policy class as BCO's, cloned from the demonstrator's TRUE actions.

    Unlike BCO it reads the withheld actions, and it needs no environment interaction.
    """
    from bco.baselines import behavioral_cloning_baseline

    true_actions = true_actions or demos.parent / "demo_actions.withheld.parquet"
    d = artifacts.read_demos(demos)
    if episodes:
        d = d.first_episodes(episodes, str(demos))
    a = artifacts.read_demo_actions(true_actions)
    arch = _arch(hidden, activation)
    cfg = _train_config(lr, batch_size, max_epochs, patience, val_fraction)
    with progress_bar("BC (true actions)", max_epochs) as advance:
        model, metrics = behavioral_cloning_baseline(
            d, a, arch, cfg, seed, artifacts.file_sha256(true_actions), lambda *_: advance(1)
        )
    out = out or demos.parent / "bc" / "policy.safetensors"
    metrics_out = metrics_out or demos.parent / "metrics" / "bc.json"
    artifacts.write_model(out, model)
    artifacts.write_json(metrics_out, metrics)
    info(f"BC policy {arch.describe()} on {metrics['samples']} true-action transitions")
    _wrote(out, metrics_out)


# --------------------------------------------------------------------------- GAIL, GAIfO, FEM


def _generator_block(ref: str) -> dict:
    """An rl-zoo3 block from 'FILE:dotted.key' (params.yaml holds the experts' TRPO blocks)."""
    path, _, key = ref.partition(":")
    if not key:
        raise BcoError(
            f"--generator must be FILE:KEY (params.yaml:domains.<d>.expert.hyperparams): {ref!r}"
        )
    node: object = config.load_params(Path(path))
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise BcoError(f"{path}: no key {key!r} (missing {part!r})")
        node = node[part]
    if not isinstance(node, dict):
        raise BcoError(f"{path}: {key} is not a mapping of TRPO settings")
    return dict(node)


@app.command()
def imitate(
    method: Annotated[
        str, typer.Argument(help="gail (s,a), gaifo (s,s', state-only) or fem (linear).")
    ],
    demos: Annotated[Path, typer.Option(help="Demos (parquet).")] = DATA
    / "cartpole"
    / "demos.parquet",
    true_actions: Annotated[
        Path | None,
        typer.Option(help="Withheld true actions, for gail and fem [default: beside the demos]"),
    ] = None,
    episodes: DemoEpisodesOpt = 0,
    generator: Annotated[
        str | None,
        typer.Option(
            help="TRPO settings, FILE:KEY [default: params.yaml:domains.<d>.expert.hyperparams]"
        ),
    ] = None,
    timesteps: Annotated[
        int, typer.Option(help="Generator environment steps (the budget).")
    ] = 100_000,
    eval_every: Annotated[int, typer.Option(help="Learning-curve point every N steps.")] = 5_000,
    eval_episodes: Annotated[int, typer.Option(help="Episodes per learning-curve point.")] = 10,
    disc_hidden: Annotated[
        str, typer.Option(help="Discriminator hidden sizes (gail, gaifo).")
    ] = "100,100",
    disc_lr: Annotated[float, typer.Option(help="Discriminator Adam learning rate.")] = 3e-4,
    disc_epochs: Annotated[int, typer.Option(help="Discriminator passes over each rollout.")] = 1,
    fem_decay: Annotated[
        float, typer.Option(help="FEM: weight of past rollouts' feature means.")
    ] = 0.9,
    reward_sign: Annotated[
        str,
        typer.Option(help="positive: reward surviving (termination = failure); negative: ending."),
    ] = "positive",
    reward_features: Annotated[
        str, typer.Option(help="Observation indices the reward sees, e.g. 0-26; 'all'.")
    ] = "all",
    expert_summary: Annotated[
        Path | None,
        typer.Option(help="Expert and random returns [default: data/experts/<domain>/expert.json]"),
    ] = None,
    seed: SeedOpt = 0,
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
    from bco.adversarial import NEEDS_ACTIONS, AdversarialSettings, train_adversarial
    from bco.expert import ExpertReference

    method = method.lower()
    hidden = _arch(disc_hidden, "tanh").hidden
    settings = AdversarialSettings(
        method=method, timesteps=timesteps, eval_every=eval_every, eval_episodes=eval_episodes,
        seed=seed, disc_hidden=hidden, disc_lr=disc_lr, disc_epochs=disc_epochs,
        fem_decay=fem_decay, reward_sign=reward_sign,
    )  # fmt: skip
    d = artifacts.read_demos(demos)
    if episodes:
        d = d.first_episodes(episodes, str(demos))
    if reward_features.strip().lower() != "all":
        indices = parse_indices(reward_features, d.env.obs_dim)
        settings = dataclasses.replace(settings, reward_features=indices)
    slug = domain_slug(d.env.env_id)
    hyper = _generator_block(generator or f"params.yaml:domains.{slug}.expert.hyperparams")
    true = None
    if NEEDS_ACTIONS[method]:
        true = artifacts.read_demo_actions(
            true_actions or demos.parent / "demo_actions.withheld.parquet"
        )
    reference = ExpertReference.load(expert_summary or DATA / "experts" / slug / "expert.json")
    out = out or demos.parent / method / "policy.safetensors"
    metrics_out = metrics_out or demos.parent / "metrics" / f"{method}.json"
    curve_out = metrics_out.with_suffix(".curve.json")
    with progress_bar(f"{method} {d.env.env_id}", timesteps) as advance:
        done = [0]

        def step_to(n: int) -> None:
            advance(n - done[0])
            done[0] = n

        model, result = train_adversarial(settings, d, true, hyper, reference, info, step_to)
    artifacts.write_model(out, model)
    artifacts.write_json(metrics_out, result["metrics"])
    artifacts.write_json(curve_out, {"curve": result["curve"]})
    m = result["metrics"]
    info(
        f"{method}: {m['post_demo_interactions']:,} post-demo interactions, last curve score "
        f"{m['final_curve_score']:.3f} ({m['train_seconds']} s)"
    )
    _wrote(out, metrics_out, curve_out)


# --------------------------------------------------------------------------- evaluate


@app.command()
def evaluate(
    policy: Annotated[Path, typer.Option(help="Policy to evaluate (safetensors).")] = DATA
    / "cartpole"
    / "policy.safetensors",
    episodes: Annotated[int, typer.Option(help="Evaluation episodes (the paper used 5000).")] = 100,
    seed: Annotated[int, typer.Option(help="Episode i starts from reset(seed + i).")] = 1_000_000,
    expert_summary: Annotated[
        Path | None,
        typer.Option(help="Expert and random returns [default: data/experts/<domain>/expert.json]"),
    ] = None,
    stochastic: Annotated[bool, typer.Option(help="Sample actions instead of the mode.")] = False,
    workers: WorkersOpt = 0,
    out: Annotated[
        Path | None, typer.Option(help="Per-episode returns [default: beside, returns.parquet]")
    ] = None,
    metrics_out: Annotated[
        Path | None, typer.Option(help="Metrics JSON [default: <folder>/metrics/evaluate.json]")
    ] = None,
    mcap_out: Annotated[
        Path | None, typer.Option(help="Also log the episodes as MCAP (state, action, reward).")
    ] = None,
) -> None:
    """Average return over many episodes and the score normalised to random = 0, expert = 1."""
    from bco.evaluate import evaluate as run
    from bco.expert import ExpertReference

    model = artifacts.read_model(policy)
    ref_path = expert_summary or DATA / "experts" / domain_slug(model.env.env_id) / "expert.json"
    reference = ExpertReference.load(ref_path)
    with progress_bar(f"evaluate {model.env.env_id}", episodes) as advance:
        table, metrics = run(model, episodes, seed, reference, not stochastic, workers, advance)
    metrics["policy_sha256"] = artifacts.file_sha256(policy)
    out = out or policy.parent / "returns.parquet"
    metrics_out = metrics_out or policy.parent / "metrics" / "evaluate.json"
    artifacts.write_returns(out, table)
    artifacts.write_json(metrics_out, metrics)
    if mcap_out is not None:
        from bco.mcap_io import episodes_stream, write_mcap

        write_mcap(mcap_out, episodes_stream(model.env, table.episodes), f"bco evaluate {policy}")
        _wrote(mcap_out)
    info(
        f"mean return {metrics['mean_return']:.2f} +/- {metrics['stderr_return']:.2f} over "
        f"{episodes} episodes; normalized score {metrics['normalized_score']:.3f}"
    )
    _wrote(out, metrics_out)


# --------------------------------------------------------------------------- BCO(alpha)


@app.command()
def improve(
    alpha: Annotated[
        float, typer.Option(help="Post-demo interactions per iteration, as a share of |I_pre|.")
    ] = 0.004,
    exploration: Annotated[
        Path, typer.Option(help="BCO(0)'s pre-demonstration transitions, I_pre.")
    ] = DATA / "cartpole" / "exploration.parquet",
    inverse_model: Annotated[
        Path | None,
        typer.Option(help="BCO(0)'s inverse model [default: beside --exploration]"),
    ] = None,
    demos: Annotated[
        Path | None, typer.Option(help="State-only demos [default: beside --exploration]")
    ] = None,
    demo_episodes: DemoEpisodesOpt = 0,
    expert_summary: Annotated[
        Path | None,
        typer.Option(help="Expert and random returns [default: data/experts/<domain>/expert.json]"),
    ] = None,
    max_iterations: Annotated[int, typer.Option(help="Iteration budget.")] = 50,
    patience: Annotated[
        int, typer.Option(help="Stop after this many iterations without a better score.")
    ] = 10,
    max_post_interactions: Annotated[
        int, typer.Option(help="Post-demo interaction budget; 0 = none.")
    ] = 0,
    target_score: Annotated[
        float, typer.Option(help="Stop once an iteration scores this (normalized); 0 = never.")
    ] = 0.0,
    eval_episodes: Annotated[int, typer.Option(help="Episodes judging each iteration.")] = 20,
    final_episodes: Annotated[
        int, typer.Option(help="Episodes of the final evaluation of the best policy.")
    ] = 100,
    final_seed: Annotated[int, typer.Option(help="Seed of the final evaluation.")] = 1_000_000,
    hidden: HiddenOpt = "linear",
    activation: ActivationOpt = "leaky_relu",
    lr: LrOpt = 1e-2,
    batch_size: BatchOpt = 64,
    max_epochs: EpochsOpt = 500,
    policy_patience: PatienceOpt = 20,
    val_fraction: ValOpt = 0.3,
    idm_lr: Annotated[float, typer.Option(help="Adam learning rate of the IDM refits.")] = 1e-2,
    idm_batch_size: Annotated[int, typer.Option(help="Minibatch size of the IDM refits.")] = 64,
    refit_max_epochs: Annotated[
        int, typer.Option(help="Epoch bound of each refit (IDM and policy, warm-started).")
    ] = 100,
    refit_patience: Annotated[int, typer.Option(help="Early-stopping patience of refits.")] = 5,
    seed: SeedOpt = 0,
    workers: WorkersOpt = 0,
    out: Annotated[
        Path | None,
        typer.Option(help="Run folder [default: <domain>/bco_alpha/a<alpha>-d<demos>]"),
    ] = None,
    metrics_out: Annotated[
        Path | None,
        typer.Option(
            help="Metrics JSON [default: <domain>/metrics/bco_alpha/a<alpha>-d<demos>.json]"
        ),
    ] = None,
) -> None:
    """BCO(alpha): run the policy, refine the inverse model, re-infer, re-clone; keep the best.

    Writes iterations.parquet, the audit file of every iteration under inferred/, policy_best,
    policy_final and the last inverse model into the run folder; a metrics JSON; and the
    iteration table again as <metrics>.iterations.json for `dvc plots`.
    Example: bco improve --alpha 0.004 --exploration data/mountaincar/exploration.parquet
    """
    from bco.evaluate import evaluate as run_evaluation
    from bco.expert import ExpertReference
    from bco.improve import ImproveSettings
    from bco.improve import improve as run

    folder = exploration.parent
    idm_path = inverse_model or folder / "inverse_model.safetensors"
    t = artifacts.read_transitions(exploration)
    idm = artifacts.read_model(idm_path, role="inverse_model")
    d_all = artifacts.read_demos(demos or folder / "demos.parquet")
    d = d_all.first_episodes(demo_episodes) if demo_episodes else d_all
    n_demos = d.n_episodes
    ref_path = expert_summary or DATA / "experts" / domain_slug(d.env.env_id) / "expert.json"
    reference = ExpertReference.load(ref_path)
    settings = ImproveSettings(
        alpha=alpha,
        max_iterations=max_iterations,
        patience=patience,
        max_post_interactions=max_post_interactions or None,
        target_score=target_score or None,
        eval_episodes=eval_episodes,
        refit_max_epochs=refit_max_epochs,
        refit_patience=refit_patience,
        seed=seed,
        workers=workers,
    )
    policy_cfg = _train_config(lr, batch_size, max_epochs, policy_patience, val_fraction)
    idm_cfg = _train_config(idm_lr, idm_batch_size, refit_max_epochs, refit_patience, val_fraction)
    label = f"a{alpha:g}-d{n_demos}"
    with progress_bar(f"BCO({alpha:g}) {d.env.env_id}", max_iterations + 1) as advance:

        def report(row: dict) -> None:
            advance(1)
            info(
                f"iteration {row['iteration']:>3}: {row['post_demo_interactions']:>8} post-demo "
                f"interactions, score {row['normalized_score']:.3f}, "
                f"{row['changed_share']:.1%} of inferred actions changed"
            )

        result = run(
            t, idm, d, reference, settings, _arch(hidden, activation), policy_cfg, idm_cfg, report
        )
    _, final = run_evaluation(
        result.best_policy, final_episodes, final_seed, reference, True, workers
    )
    # BCO(0) on the same demos, under the same protocol: what BCO(alpha) has to improve on.
    _, bco0 = run_evaluation(
        result.bco0_policy, final_episodes, final_seed, reference, True, workers
    )
    metrics = {
        "env_id": d.env.env_id,
        "alpha": alpha,
        "demo_episodes": n_demos,
        "pre_demo_interactions": result.pre_demo_interactions,
        "interactions_per_iteration": result.meta["interactions_per_iteration"],
        "post_demo_interactions": result.post_demo_interactions,
        "post_demo_interactions_to_best": result.post_demo_interactions_to_best,
        "evaluation_interactions": int(result.rows[-1]["evaluation_interactions"]),
        "iterations": len(result.rows) - 1,
        "best_iteration": result.best_iteration,
        "stop_reason": result.stop_reason,
        "bco0_normalized_score": bco0["normalized_score"],
        "bco0_mean_return": bco0["mean_return"],
        "bco0_stderr_return": bco0["stderr_return"],
        "best_iteration_score": result.rows[result.best_iteration]["normalized_score"],
        "final_policy_iteration_score": result.rows[-1]["normalized_score"],
        "episodes": final["episodes"],
        "mean_return": final["mean_return"],
        "stderr_return": final["stderr_return"],
        "expert_return": final["expert_return"],
        "random_return": final["random_return"],
        "normalized_score": final["normalized_score"],
    }
    out = out or folder / "bco_alpha" / label
    metrics_out = metrics_out or folder / "metrics" / "bco_alpha" / f"{label}.json"
    with artifacts.atomic_dir(out) as tmp:
        run_meta = {k: metrics[k] for k in ("alpha", "demo_episodes", "stop_reason")}
        artifacts.write_iterations(tmp / "iterations.parquet", d.env, result.rows, run_meta)
        for audit in result.inferred:
            artifacts.write_inferred(
                tmp / "inferred" / f"iteration-{audit.bco_iteration:03d}.parquet", audit
            )
        artifacts.write_model(tmp / "policy_best.safetensors", result.best_policy)
        artifacts.write_model(tmp / "policy_final.safetensors", result.final_policy)
        artifacts.write_model(tmp / "inverse_model_final.safetensors", result.final_inverse_model)
    plots_out = metrics_out.with_suffix(".iterations.json")
    artifacts.write_json(plots_out, result.rows)
    artifacts.write_json(metrics_out, metrics)
    info(
        f"BCO({alpha:g}), {n_demos} demos: best iteration {result.best_iteration} of "
        f"{metrics['iterations']} ({result.stop_reason}); {metrics['post_demo_interactions']} "
        f"post-demo interactions; normalized score {metrics['normalized_score']:.3f} over "
        f"{final_episodes} episodes"
    )
    _wrote(out, metrics_out, plots_out)


# --------------------------------------------------------------------------- reports


@app.command()
def report(
    data: Annotated[Path, typer.Option(help="Folder holding data/<domain>/metrics.")] = DATA,
    params: Annotated[Path, typer.Option(help="Params file, for each domain's demo count.")] = Path(
        "params.yaml"
    ),
    out_dir: Annotated[
        Path | None,
        typer.Option(help="Write results.md, figures/*.png and plots/*.json here (e.g. reports)."),
    ] = None,
    readme: Annotated[
        Path | None,
        typer.Option(help="Also put the tables between the report markers of this markdown file."),
    ] = None,
) -> None:
    """Results from the metrics: every method's score and interactions, the paper's claims,
    seed sweeps and Table 1 as markdown; with --out-dir also the figures and DVC plot data."""
    from bco import report as rep

    demos_used: dict[str, int] = {}
    if params.is_file():
        for name, dom in config.load_params(params)["domains"].items():
            used = (dom.get("demos") or {}).get("used")
            if used is not None:
                demos_used[name] = int(used)
    results = rep.collect(data, demos_used) if data.is_dir() else {}
    table1 = rep.table1_markdown(data) if data.is_dir() else ""
    if not results and not table1:
        raise BcoError(f"{data}: no metrics found (run `dvc repro` first)")
    sections = []
    if results:
        sections += ["## Every method, default params\n", rep.results_markdown(results)]
        sections += ["## Interactions to reach BCO(0)'s score\n", rep.interaction_markdown(results)]
        sweep = rep.sweep_markdown(results)
        if sweep:
            sections += ["## Seed sweeps\n", sweep]
    if table1:
        sections += ["## BCO(alpha): Table 1\n", table1]
    text = "\n".join(sections)
    typer.echo(text)
    if readme is not None:
        rep.replace_between_markers(readme, text)
        _wrote(readme)
    if out_dir is None:
        return
    written = [out_dir / "results.md"]
    with artifacts.atomic_path(written[0]) as tmp:
        tmp.write_text(text + "\n")
    rows = rep.plot_rows(results)
    for name, table in rows.items():
        written.append(out_dir / "plots" / f"{name}.json")
        artifacts.write_json(written[-1], table)
    if results:
        from bco import plots

        figures = out_dir / "figures"
        plots.interactions_figure(results, figures / "interactions.png")
        env_ids = {k: r.env_id for k, r in results.items()}
        plots.demos_figure(rows["by_demos"], env_ids, figures / "demos.png")
        written += [figures / "interactions.png", figures / "demos.png"]
        if any(r.bco_alpha for r in results.values()):
            plots.alpha_figure(results, figures / "bco_alpha.png")
            written.append(figures / "bco_alpha.png")
    _wrote(*written)


# --------------------------------------------------------------------------- experts


@expert_app.command("train")
def expert_train(
    domain: Annotated[str, typer.Argument(help="Domain name in params.yaml (cartpole, ...).")],
    params: Annotated[Path, typer.Option(help="Params file holding the domain.")] = Path(
        "params.yaml"
    ),
    seed: Annotated[int | None, typer.Option(help="Training seed [default: from params]")] = None,
    eval_episodes: Annotated[int, typer.Option(help="Episodes for the returns.")] = 100,
    out: Annotated[
        Path | None, typer.Option(help="Folder [default: data/experts/<domain>]")
    ] = None,
) -> None:
    """Train an expert with TRPO and rl-zoo3's settings from params.yaml (minutes to hours).

    Writes policy.safetensors and expert.json (deterministic expert return and random return
    over --eval-episodes episodes, learning curve). Not part of `dvc repro`: commit the result.
    """
    from bco.expert import save_expert, train_expert

    p = config.load_params(params)
    dom = config.domain(p, domain)
    expert_cfg = dom.get("expert")
    if not expert_cfg:
        raise BcoError(f"{params}: domain {domain!r} has no 'expert' section")
    hyper = dict(expert_cfg["hyperparams"])
    seed = int(expert_cfg.get("seed", 0)) if seed is None else seed
    out = out or DATA / "experts" / domain
    stop = expert_cfg.get("stop_at_return")
    model, summary = train_expert(
        config.env_spec(dom),
        hyper,
        seed,
        eval_episodes,
        log=info,
        stop_at_return=None if stop is None else float(stop),
        checkpoint=out / "checkpoint.safetensors",
        checkpoint_every=int(float(expert_cfg.get("checkpoint_every", 0))),
    )
    save_expert(out, model, summary)
    info(
        f"expert return {summary['expert_return']:.2f}, random {summary['random_return']:.2f} "
        f"after {summary['train_timesteps']} steps ({summary['train_seconds']} s)"
    )
    _wrote(out / "policy.safetensors", out / "expert.json")


@app.callback(invoke_without_command=True)
def _root(
    version: Annotated[bool, typer.Option("--version", help="Print the version.")] = False,
) -> None:
    if version:
        typer.echo(f"bco {__version__}")
        raise typer.Exit()


def main(argv: list[str] | None = None) -> None:
    """Entry point: user errors become one line on stderr and exit status 2."""
    try:
        app(args=argv, prog_name="bco", standalone_mode=False)
    except BcoError as exc:
        if os.environ.get("BCO_DEBUG"):
            raise
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except click.exceptions.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        typer.echo("aborted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        sys.exit(130)


if __name__ == "__main__":
    main()
