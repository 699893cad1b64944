"""Demonstrations recorded elsewhere: the dataset layouts people bring, read into trajectories.

Each reader keeps its format's own episode convention and hands `RecordedEpisode`s (every
visited state; actions and rewards where the file has them) to the import core,
`bco.stages.demos.demos_from_recording`. No reader ever unpickles: npz files are opened with
`allow_pickle=False`, and a dataset that needs a pickle (object arrays) is refused.

- MCAP: JSON messages on a topic (bco.io.mcap).
- LeRobot dataset folders (v3.0 and v2.1): `meta/info.json` and parquet under `data/`, one row
  per frame; read with pyarrow by the documented layout, because the `lerobot` package pulls in
  video decoding, the Hugging Face hub and `datasets`, none of which a state-only import needs.
- Minari datasets (a folder, or an id under $MINARI_DATASETS_PATH): read by Minari itself.
- D4RL-style HDF5: flat `observations`, `actions`, `rewards`, `terminals`, `timeouts`
  (optionally `next_observations`); read with h5py, as D4RL itself does.
- imitation's trajectories: npz (`imitation.data.types.save`) or parquet (one row per trajectory,
  as its Hugging Face datasets are written).
- stable-baselines' expert datasets (npz: `obs`, `actions`, `episode_starts`, ...).
- Any parquet or CSV table with named columns.
"""

from __future__ import annotations

import itertools
import json
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io.files import file_sha256, require_file
from bco.settings import DEMO_FORMATS, ImportDemosSettings
from bco.types import RecordedEpisode

_MCAP_MAGIC = b"\x89MCAP"
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_ZIP_MAGIC = b"PK\x03\x04"


@dataclass
class Recording:
    """What a dataset file holds, in its own episode convention turned into ours."""

    episodes: list[RecordedEpisode]
    format: str
    meta: dict[str, Any]


def read_recording(source: Path | str, env: EnvInfo, settings: ImportDemosSettings) -> Recording:
    """The trajectories of a dataset file or folder, its format detected unless given."""
    path = _locate(str(source))
    kind = settings.format if settings.format != "auto" else detect_format(path)
    episodes = _READERS[kind](path, env, settings)
    meta = {"source": path.name, "format": kind}
    if path.is_file():
        meta["source_sha256"] = file_sha256(path)
    return Recording(episodes, kind, meta)


def _locate(source: str) -> Path:
    """A file or folder, or a Minari dataset id under Minari's datasets folder."""
    path = Path(source)
    if path.exists():
        return path
    if "/" in source or "-v" in source:
        from minari.storage.datasets_root_dir import get_dataset_path

        stored = get_dataset_path(source)
        if (stored / "data").is_dir():
            return stored
    return require_file(path, "demonstration dataset")  # refuses, naming the path


def detect_format(path: Path) -> str:
    """The format of a dataset, from its layout (folders) or its first bytes and keys (files)."""
    if path.is_dir():
        if (path / "meta" / "info.json").is_file():
            return "lerobot"
        if (path / "data" / "metadata.json").is_file() or (path / "metadata.json").is_file():
            return "minari"
        if (path / "state.json").is_file() and any(path.glob("*.arrow")):
            return "imitation"  # a Hugging Face dataset, as imitation's `save` writes it
        raise BcoError(
            f"{path}: a folder that is neither a LeRobot dataset (meta/info.json), a Minari "
            "dataset (data/metadata.json) nor imitation's saved trajectories (state.json and "
            "*.arrow); pass --format"
        )
    with path.open("rb") as f:
        head = f.read(8)
    if head.startswith(_MCAP_MAGIC):
        return "mcap"
    if head.startswith(_HDF5_MAGIC):
        return "d4rl"
    if head.startswith(_ZIP_MAGIC):
        keys = set(_npz(path).files)
        if {"obs", "acts", "indices"} <= keys:
            return "imitation"
        if {"obs", "episode_starts"} <= keys:
            return "sb3"
        raise BcoError(
            f"{path}: an npz file with keys {sorted(keys)}, neither imitation's (obs, acts, "
            "indices) nor stable-baselines' (obs, actions, episode_starts); pass --format"
        )
    if head.startswith(b"PAR1"):
        names = set(_parquet_schema(path).names)
        return "imitation" if {"obs", "acts"} <= names else "table"
    if path.suffix.lower() == ".csv":
        return "table"
    raise BcoError(
        f"{path}: not a format bco reads (MCAP, HDF5, npz, parquet or CSV by content); pass "
        f"--format, one of {', '.join(DEMO_FORMATS[1:])}"
    )


# --------------------------------------------------------------------------- MCAP


def _read_mcap(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    from bco.io.mcap import read_mcap_states

    fields = [f.strip() for f in s.fields.split(",") if f.strip()]
    if not fields:
        raise BcoError("--fields names no message field; give the fields that form the state")
    if not s.episode_field and s.split_gap <= 0:
        raise BcoError("without --episode-field, give --split-gap (seconds) to split episodes")
    episodes = read_mcap_states(path, s.topic, fields, s.episode_field or None, s.split_gap)
    return [RecordedEpisode(obs, None, None, terminated=False) for obs in episodes]


# --------------------------------------------------------------------------- npz


def _npz(path: Path) -> Any:
    try:
        return np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise BcoError(f"{path}: not a readable npz file ({exc})") from None


def _array(data: Any, key: str, path: Path, required: bool = True) -> np.ndarray | None:
    """One array of an npz file; object arrays (pickles) and unreadable members refused."""
    if key not in data.files:
        if required:
            raise BcoError(f"{path}: no {key!r} array (the file has {sorted(data.files)})")
        return None
    try:
        return np.asarray(data[key])
    except ValueError as exc:  # numpy refuses to unpickle an object array
        if "pickle" in str(exc):
            raise BcoError(
                f"{path}: {key!r} is an object array, which only a pickle can load; bco never "
                "loads pickles: save it as a numeric array"
            ) from None
        raise BcoError(f"{path}: {key!r} cannot be read ({exc})") from None
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise BcoError(f"{path}: not a readable npz file ({exc})") from None


def _numeric(values: np.ndarray, key: str, path: Path) -> np.ndarray:
    if not (np.issubdtype(values.dtype, np.number) or values.dtype == np.bool_):
        raise BcoError(f"{path}: {key!r} holds {values.dtype} values, expected numbers")
    return values


def _read_imitation_npz(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """imitation's layout: `acts` split at `indices`; each trajectory's T + 1 states in `obs`."""
    data = _npz(path)
    obs = _numeric(_array(data, "obs", path), "obs", path)
    acts = _numeric(_array(data, "acts", path), "acts", path)
    indices = _array(data, "indices", path).astype(np.int64)
    rews = _array(data, "rews", path, required=False)
    terminal = _array(data, "terminal", path, required=False)
    n = len(indices) + 1
    if len(obs) != len(acts) + n:
        raise BcoError(
            f"{path}: {len(obs)} states and {len(acts)} actions in {n} trajectories; imitation "
            f"keeps T + 1 states per trajectory, so there should be {len(acts) + n} states"
        )
    if len(indices) and (np.any(np.diff(indices) < 0) or indices[0] < 0 or indices[-1] > len(acts)):
        raise BcoError(f"{path}: 'indices' must be increasing split points within 'acts'")
    if rews is not None and len(rews) != len(acts):
        raise BcoError(f"{path}: {len(rews)} rewards for {len(acts)} actions")
    if terminal is not None and len(terminal) != n:
        raise BcoError(f"{path}: 'terminal' has {len(terminal)} flags for {n} trajectories")
    act_parts = np.split(acts, indices)
    obs_parts = np.split(obs, indices + np.arange(1, n))
    rew_parts = np.split(rews, indices) if rews is not None else [None] * n
    return [
        RecordedEpisode(o, a, r, terminated=bool(terminal[i]) if terminal is not None else False)
        for i, (o, a, r) in enumerate(zip(obs_parts, act_parts, rew_parts, strict=True))
    ]


def _read_sb3(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """stable-baselines' expert datasets: flat rows, `episode_starts` marking each episode's
    first; no final state, so an episode's last action leads nowhere and is dropped."""
    data = _npz(path)
    obs = _numeric(_array(data, "obs", path), "obs", path)
    starts = _array(data, "episode_starts", path).astype(bool).reshape(-1)
    actions = _array(data, "actions", path, required=False)
    rewards = _array(data, "rewards", path, required=False)
    returns = _array(data, "episode_returns", path, required=False)
    for key, values in (("episode_starts", starts), ("actions", actions), ("rewards", rewards)):
        if values is not None and len(values) != len(obs):
            raise BcoError(f"{path}: {len(values)} {key} for {len(obs)} states")
    if len(starts) and not starts[0]:
        raise BcoError(f"{path}: 'episode_starts' must mark the first row as a start")
    bounds = [*np.flatnonzero(starts).tolist(), len(obs)]
    if returns is not None and len(returns) < len(bounds) - 1:
        raise BcoError(f"{path}: {len(returns)} episode returns for {len(bounds) - 1} episodes")
    if actions is not None:
        actions = _numeric(actions, "actions", path)
    out = []
    for i, (a, b) in enumerate(_spans(bounds)):
        out.append(
            RecordedEpisode(
                obs[a:b],
                None if actions is None else actions[a : b - 1],
                None if rewards is None else rewards[a : b - 1],
                terminated=False,  # the layout does not say how an episode ended
                episode_return=None if returns is None else float(returns[i]),
            )
        )
    return out


def _spans(bounds: Sequence[int]) -> list[tuple[int, int]]:
    """Consecutive (start, end) pairs of a list of boundaries."""
    return list(itertools.pairwise(bounds))


# --------------------------------------------------------------------------- HDF5


def _read_d4rl(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """D4RL's flat layout: an episode ends where `terminals` or `timeouts` is set. Without
    `next_observations` an episode's last action leads nowhere and is dropped."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            arrays = {
                key: _hdf5_array(f, key, path)
                for key in (
                    "observations",
                    "actions",
                    "rewards",
                    "terminals",
                    "timeouts",
                    "next_observations",
                )
                if key in f
            }
    except OSError as exc:
        raise BcoError(f"{path}: not a readable HDF5 file ({exc})") from None
    if "observations" not in arrays:
        raise BcoError(f"{path}: no 'observations' dataset; a D4RL-style file has one")
    obs = arrays["observations"]
    n = len(obs)
    for key, values in arrays.items():
        if len(values) != n:
            raise BcoError(f"{path}: {key!r} has {len(values)} rows, 'observations' {n}")
    terminals = arrays.get("terminals", np.zeros(n)).astype(bool).reshape(-1)
    timeouts = arrays.get("timeouts", np.zeros(n)).astype(bool).reshape(-1)
    ends = terminals | timeouts
    ends[-1] = True
    nxt, actions, rewards = (arrays.get(k) for k in ("next_observations", "actions", "rewards"))
    out = []
    for a, b in _spans([0, *(np.flatnonzero(ends) + 1).tolist()]):
        states = obs[a:b] if nxt is None else np.concatenate([obs[a:b], nxt[b - 1 : b]])
        t = len(states) - 1
        out.append(
            RecordedEpisode(
                states,
                None if actions is None else actions[a : a + t],
                None if rewards is None else rewards[a : a + t].reshape(-1),
                terminated=bool(terminals[b - 1]) and nxt is not None,
            )
        )
    return out


def _hdf5_array(f: Any, key: str, path: Path) -> np.ndarray:
    node = f[key]
    if not hasattr(node, "dtype"):
        raise BcoError(f"{path}: {key!r} is a group, expected a dataset")
    if not (np.issubdtype(node.dtype, np.number) or node.dtype == np.bool_):
        raise BcoError(f"{path}: {key!r} holds {node.dtype} values, expected numbers")
    try:
        return np.asarray(node[()])
    except OSError as exc:
        raise BcoError(f"{path}: {key!r} cannot be read, truncated or corrupt ({exc})") from None


# --------------------------------------------------------------------------- Minari


def _read_minari(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """A Minari dataset, read by Minari: per episode T + 1 observations and T actions."""
    from minari import MinariDataset

    data = path / "data" if (path / "data" / "metadata.json").is_file() else path
    try:
        dataset = MinariDataset(data)
        episodes = list(dataset.iterate_episodes())
    except Exception as exc:  # Minari's own errors have no common base class
        reason = f"{type(exc).__name__}: {exc}"
        raise BcoError(f"{path}: Minari cannot read the dataset ({reason})") from None
    return [
        RecordedEpisode(
            flat_observations(e.observations, s.obs_keys, str(path)),
            np.asarray(e.actions),
            np.asarray(e.rewards, dtype=np.float64),
            terminated=bool(np.asarray(e.terminations)[-1]) if len(e.terminations) else False,
        )
        for e in episodes
    ]


def flat_observations(obs: Any, keys: str, where: str) -> np.ndarray:
    """(T + 1, d) states from an array, or from a dict of arrays (a Dict observation space):
    the chosen keys in the order given, or every key in sorted order, as gymnasium's
    FlattenObservation orders them."""
    if not isinstance(obs, dict):
        if keys:
            raise BcoError(f"{where}: --obs-keys given, but the observations are not a dict")
        arr = np.asarray(obs)
        return arr.reshape(len(arr), -1) if arr.ndim > 2 else arr
    names = [k.strip() for k in keys.split(",") if k.strip()] or sorted(obs)
    missing = [k for k in names if k not in obs]
    if missing:
        raise BcoError(
            f"{where}: the observations have no key {missing[0]!r}; they have {sorted(obs)}"
        )
    parts = [flat_observations(obs[k], "", where) for k in names]
    return np.concatenate([p.reshape(len(p), -1) for p in parts], axis=1)


# --------------------------------------------------------------------------- parquet / CSV


def _parquet_schema(path: Path) -> pa.Schema:
    try:
        return pq.read_schema(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise BcoError(f"{path}: not a readable parquet file ({exc})") from None


def _table(path: Path) -> pa.Table:
    try:
        if path.suffix.lower() == ".csv":
            import pyarrow.csv as pacsv

            return pacsv.read_csv(path)
        return pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        kind = "CSV" if path.suffix.lower() == ".csv" else "parquet"
        raise BcoError(f"{path}: not a readable {kind} file ({exc})") from None


def _matrix(table: pa.Table, names: Sequence[str], path: Path) -> np.ndarray:
    """Columns (numbers, or fixed- or variable-size lists of numbers) side by side as rows."""
    parts = []
    for name in names:
        if name not in table.column_names:
            raise BcoError(f"{path}: no column {name!r} (columns: {table.column_names})")
        col = table.column(name).combine_chunks()
        if col.null_count:
            raise BcoError(f"{path}: column {name!r} has {col.null_count} missing values")
        if pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
            lengths = pa.compute.list_value_length(col).to_numpy(zero_copy_only=False)
            if len(set(lengths.tolist())) > 1:
                raise BcoError(f"{path}: column {name!r} holds lists of different lengths")
            values = col.flatten().to_numpy(zero_copy_only=False)
            parts.append(values.reshape(len(col), -1))
        else:
            parts.append(col.to_numpy(zero_copy_only=False).reshape(len(col), 1))
        if not np.issubdtype(parts[-1].dtype, np.number):
            raise BcoError(f"{path}: column {name!r} holds {col.type}, expected numbers")
    return np.concatenate(parts, axis=1)


def _columns(text: str) -> list[str]:
    return [c.strip() for c in text.split(",") if c.strip()]


def _episodes_of(table: pa.Table, column: str, path: Path) -> np.ndarray:
    if column not in table.column_names:
        raise BcoError(
            f"{path}: no episode column {column!r} (columns: {table.column_names}); name it "
            "with --episode-column"
        )
    values = _matrix(table, [column], path)[:, 0]
    if values.dtype.kind not in "iu":
        raise BcoError(f"{path}: episode column {column!r} must hold integers")
    return values.astype(np.int64)


def _rows_table(
    table: pa.Table, path: Path, s: ImportDemosSettings, *, last_action_dropped: bool = True
) -> list[RecordedEpisode]:
    """One row per frame (LeRobot's convention and plain tables): the action of a frame leads to
    the next frame, so each episode's last action leads nowhere and is dropped; a reward column
    (`next.reward`) is the reward of that step."""
    obs = _matrix(table, _columns(s.obs_columns), path)
    episodes = _episodes_of(table, s.episode_column, path)
    actions_cols = [c for c in _columns(s.action_columns) if c in table.column_names]
    actions = _matrix(table, actions_cols, path) if actions_cols else None
    has_reward = s.reward_column and s.reward_column in table.column_names
    rewards = _matrix(table, [s.reward_column], path)[:, 0] if has_reward else None
    if "frame_index" in table.column_names:  # LeRobot's own order within an episode
        frames = _matrix(table, ["frame_index"], path)[:, 0]
        order = np.lexsort((frames, episodes))
    else:
        order = np.argsort(episodes, kind="stable")  # file order within an episode
    out = []
    for e in dict.fromkeys(episodes[order].tolist()):
        rows = order[episodes[order] == e]
        t = len(rows) - 1 if last_action_dropped else len(rows)
        out.append(
            RecordedEpisode(
                obs[rows],
                None if actions is None else actions[rows[:t]],
                None if rewards is None else rewards[rows[:t]].astype(np.float64),
                terminated=False,
            )
        )
    return out


def _read_table(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    return _rows_table(_table(path), path, s)


def _read_lerobot(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """A LeRobot dataset folder: every parquet file under data/ (v3.0: many episodes per file;
    v2.1: one per episode), with the state feature meta/info.json declares."""
    try:
        info = json.loads((path / "meta" / "info.json").read_text())
    except (OSError, ValueError) as exc:
        raise BcoError(f"{path}: meta/info.json is not readable JSON ({exc})") from None
    features = info.get("features") if isinstance(info, dict) else None
    if not isinstance(features, dict):
        raise BcoError(f"{path}: meta/info.json has no 'features' mapping")
    wanted = _columns(s.obs_columns)
    missing = [c for c in wanted if c not in features]
    if missing:
        raise BcoError(
            f"{path}: the dataset has no feature {missing[0]!r} (features: {sorted(features)}); "
            "name the state with --obs-columns"
        )
    files = sorted((path / "data").rglob("*.parquet"))
    if not files:
        raise BcoError(f"{path}: no parquet files under data/")
    tables = [_table(f) for f in files]
    try:
        table = pa.concat_tables(tables, promote_options="default")
    except pa.ArrowInvalid as exc:
        raise BcoError(f"{path}: the data files disagree on their columns ({exc})") from None
    return _rows_table(table, path, s)


def _arrow_folder(path: Path) -> pa.Table:
    """A Hugging Face dataset saved to disk: Arrow stream files, read by pyarrow (the
    `datasets` package is not needed to read them)."""
    try:
        parts = [pa.ipc.open_stream(f).read_all() for f in sorted(path.glob("*.arrow"))]
        return pa.concat_tables(parts)
    except (pa.ArrowInvalid, OSError) as exc:
        raise BcoError(f"{path}: the .arrow files are not readable ({exc})") from None


def _read_imitation(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """imitation's trajectories as a table (parquet, or its saved Hugging Face dataset): one row
    per trajectory, obs with its T + 1 states; or its npz layout."""
    if path.is_dir():
        table = _arrow_folder(path)
    else:
        with path.open("rb") as f:
            if f.read(4) != b"PAR1":
                return _read_imitation_npz(path, env, s)
        table = _table(path)
    if not {"obs", "acts"} <= set(table.column_names):
        raise BcoError(f"{path}: no 'obs' and 'acts' columns (columns: {table.column_names})")
    kept = [c for c in ("obs", "acts", "rews", "terminal") if c in table.column_names]
    out = []
    for i, row in enumerate(table.select(kept).to_pylist()):
        try:
            obs = np.asarray(row["obs"], dtype=np.float64)
            acts = np.asarray(row["acts"], dtype=np.float64)
            rews = None if row.get("rews") is None else np.asarray(row["rews"], np.float64)
        except (ValueError, TypeError):
            raise BcoError(
                f"{path}: trajectory {i}'s obs, acts or rews are ragged or not numbers"
            ) from None
        out.append(RecordedEpisode(obs, acts, rews, terminated=bool(row.get("terminal"))))
    return out


_READERS: dict[str, Callable[[Path, EnvInfo, ImportDemosSettings], list[RecordedEpisode]]] = {
    "mcap": _read_mcap,
    "lerobot": _read_lerobot,
    "minari": _read_minari,
    "d4rl": _read_d4rl,
    "imitation": _read_imitation,
    "sb3": _read_sb3,
    "table": _read_table,
}
