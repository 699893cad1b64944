"""Exports to other tools: Minari datasets and `imitation` trajectories; policies as ONNX.

Both take whole trajectories: every visited state (T + 1), the T actions (true for exploration,
inferred for demos), rewards where known, and whether the trajectory ended in a terminal state.
"""

from __future__ import annotations

import json
import os
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bco import layout
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io import tables
from bco.io.files import Outputs, atomic_path, check_output


@dataclass
class Trajectory:
    obs: np.ndarray  # (T + 1, obs_dim)
    acts: np.ndarray  # (T,) or (T, act_dim)
    rews: np.ndarray | None  # (T,), None when unknown (demos)
    terminal: bool  # ended in a terminal state (not cut by a time limit or the recording)
    truncated: bool


def trajectories_of(path: Path | str) -> tuple[EnvInfo, list[Trajectory]]:
    """Trajectories of a transitions file (true actions, rewards) or an audit file (inferred
    actions; rewards unknown)."""
    schema = tables.schema_of(path)
    if schema == tables.EXPLORATION:
        t = tables.read_transitions(path)
        rows_of = _episode_rows(t.episode_index)
        return t.env, [
            Trajectory(
                obs=np.concatenate([t.obs[r], t.next_obs[r[-1:]]]),
                acts=t.actions[r],
                rews=t.rewards[r].astype(np.float64),
                terminal=bool(t.terminated[r[-1]]),
                truncated=bool(t.truncated[r[-1]]),
            )
            for r in rows_of
        ]
    if schema == tables.INFERRED:
        x = tables.read_inferred(path)
        return x.env, [
            Trajectory(
                obs=np.concatenate([x.obs[r], x.next_obs[r[-1:]]]),
                acts=x.actions[r],
                rews=None,
                terminal=False,  # an audit file does not record how the demo ended
                truncated=True,
            )
            for r in _episode_rows(x.episode_index)
        ]
    raise BcoError(
        f"{path}: a {schema} file has no actions; export exploration transitions or an "
        "inferred-actions (audit) file"
    )


def _episode_rows(episode_index: np.ndarray) -> list[np.ndarray]:
    return [np.flatnonzero(episode_index == e) for e in dict.fromkeys(episode_index.tolist())]


def write_imitation(path: Path | str, trajectories: list[Trajectory]) -> None:
    """The `imitation` library's trajectory layout, one row per trajectory, as parquet.

    Columns as imitation.data.huggingface_utils.trajectories_to_dict writes them: obs (T + 1
    states), acts (T), infos (T jsonpickled dicts, here empty), terminal, and rews when every
    trajectory has rewards. `datasets.Dataset.from_parquet(path)` wrapped in imitation's
    `TrajectoryDatasetSequence` gives back the trajectories.
    """
    columns = {
        "obs": [t.obs.tolist() for t in trajectories],
        "acts": [t.acts.tolist() for t in trajectories],
        "infos": [[json.dumps({})] * len(t.acts) for t in trajectories],
        "terminal": [t.terminal for t in trajectories],
    }
    if all(t.rews is not None for t in trajectories):
        columns["rews"] = [t.rews.tolist() for t in trajectories]  # type: ignore[union-attr]
    with atomic_path(path) as tmp:
        pq.write_table(pa.table(columns), tmp, compression="zstd")


def write_minari(
    root: Path | str, dataset_id: str, env: EnvInfo, trajectories: list[Trajectory]
) -> Path:
    """A Minari dataset (its own layout, written by Minari) under `root`; returns its folder."""
    from minari.data_collector import EpisodeBuffer
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except ValueError as exc:
        raise BcoError(f"minari refused the dataset {dataset_id!r}: {exc}") from None
    root = Path(root).resolve()
    if (root / dataset_id).exists():
        raise BcoError(
            f"minari refused the dataset {dataset_id!r}: it already exists in {root}; remove it "
            "or choose another --dataset-id"
        )
    made = env.spec.make()
    obs_dtype, act_dtype = made.observation_space.dtype, made.action_space.dtype
    made.close()
    buffers = [
        EpisodeBuffer(
            id=i,
            observations=t.obs.astype(obs_dtype),  # Minari checks the space's dtype
            actions=t.acts.astype(act_dtype),
            rewards=(t.rews if t.rews is not None else np.zeros(len(t.acts))).tolist(),
            terminations=[False] * (len(t.acts) - 1) + [t.terminal],
            truncations=[False] * (len(t.acts) - 1) + [t.truncated and not t.terminal],
        )
        for i, t in enumerate(trajectories)
    ]
    # Minari writes into its datasets folder itself: let it write into a scratch folder and
    # move the finished dataset into place, so that a failure leaves nothing in `root`.
    final = root / dataset_id
    with Outputs(folders=(final,)).staged() as (staged,):
        scratch = staged / ".minari"
        _create(scratch, dataset_id, env, buffers)
        for part in (scratch / dataset_id).iterdir():
            os.replace(part, staged / part.name)
        shutil.rmtree(scratch)
    return final


def _create(scratch: Path, dataset_id: str, env: EnvInfo, buffers: list) -> None:
    import minari

    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(scratch)
    try:
        with warnings.catch_warnings():
            # Minari asks for an author, e-mail, code link and evaluation env; none is ours.
            warnings.simplefilter("ignore", UserWarning)
            minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env.env_id,
                algorithm_name="bco",
                description="exported by bco (rewards are zero where the source had none)",
                data_format="arrow",
            )
    except ValueError as exc:
        raise BcoError(f"minari refused the dataset {dataset_id!r}: {exc}") from None
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


ExportFormat = Literal["mcap", "imitation", "minari", "onnx"]


def export(source: Path, to: str, out: Path | None, dataset_id: str | None) -> tuple[Path, str]:
    """`source` (exploration, demos or an audit file) as MCAP, `imitation` trajectories or a
    Minari dataset, or a policy as ONNX; the path written and a one-line summary."""
    if to == "onnx" or source.suffix == ".safetensors":
        return _export_policy(source, to, out)
    if to == "mcap":
        from bco.io.mcap import stream_of, write_mcap

        stream = stream_of(source)
        out = check_output(out or source.with_suffix(".mcap"))
        write_mcap(out, stream, source, "bco export")
        return out, f"{len(stream.states)} states of {stream.env.env_id} (dt {stream.env.dt} s)"
    env, trajectories = trajectories_of(source)
    if to == "imitation":
        out = check_output(out or source.with_name(source.stem + ".imitation.parquet"))
        write_imitation(out, trajectories)
    else:
        slug = layout.domain_slug(env.env_id)
        name = dataset_id or f"bco/{slug}-{source.stem.replace('_', '-')}-v0"
        default = Path.home() / ".minari" / "datasets"
        out = write_minari(
            out or Path(os.environ.get("MINARI_DATASETS_PATH", default)), name, env, trajectories
        )
    return out, f"{len(trajectories)} trajectories of {env.env_id} as {to}"


def _export_policy(source: Path, to: str, out: Path | None) -> tuple[Path, str]:
    """A policy or expert (safetensors) as an ONNX graph."""
    from bco.io.models import read_model
    from bco.io.onnx import write_onnx
    from bco.models import ROLES_THAT_ACT

    if to != "onnx":
        raise BcoError(f"{source}: a model exports to ONNX (--to onnx), not to {to}")
    model = read_model(source, role=ROLES_THAT_ACT)
    out = check_output(out or source.with_suffix(".onnx"))
    write_onnx(out, model, source)
    members = f", {len(model.members())} members" if model.others else ""
    return out, f"{model.role} for {model.env.env_id} ({model.architecture.describe()}{members})"
