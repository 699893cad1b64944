"""Demonstrations recorded elsewhere: the dataset layouts people bring, read into trajectories.

Each reader keeps its format's own episode convention and hands `RecordedEpisode`s (every
visited state; actions and rewards where the file has them) to the import core,
`bco.stages.demos.demos_from_recording`. No reader ever unpickles: npz files are opened with
`allow_pickle=False`, and a dataset that needs a pickle (object arrays) is refused.

- MCAP: JSON messages on a topic (bco.io.mcap).
- LeRobot dataset folders (v3.0 and v2.1): `meta/info.json` and parquet under `data/`, one row
  per frame (bco.io.dataset_tables).
- Minari datasets (a folder, or an id under $MINARI_DATASETS_PATH): read by Minari itself.
- D4RL-style HDF5: flat `observations`, `actions`, `rewards`, `terminals`, `timeouts`
  (optionally `next_observations`); read with h5py, as D4RL itself does.
- imitation's trajectories: npz, or a table of them (parquet, or the Hugging Face dataset folder
  its `save` writes; bco.io.dataset_tables).
- stable-baselines' expert datasets (npz: `obs`, `actions`, `episode_starts`, ...).
- Any parquet or CSV table with named columns (bco.io.dataset_tables).
"""

from __future__ import annotations

import itertools
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io.dataset_tables import parquet_schema, read_imitation_table, read_lerobot, read_table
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
        names = set(parquet_schema(path).names)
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


def _read_imitation(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """imitation's trajectories: its npz layout, or a table of them (parquet, saved dataset)."""
    if not path.is_dir():
        with path.open("rb") as f:
            if f.read(4) != b"PAR1":
                return _read_imitation_npz(path, env, s)
    return read_imitation_table(path)


_READERS: dict[str, Callable[[Path, EnvInfo, ImportDemosSettings], list[RecordedEpisode]]] = {
    "mcap": _read_mcap,
    "lerobot": read_lerobot,
    "minari": _read_minari,
    "d4rl": _read_d4rl,
    "imitation": _read_imitation,
    "sb3": _read_sb3,
    "table": read_table,
}
