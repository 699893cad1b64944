"""Tabular demo layouts: LeRobot dataset folders, imitation's trajectory tables, and plain
parquet or CSV tables with named columns, read with pyarrow (bco.io.datasets detects them).

LeRobot is read by its documented layout, not with the `lerobot` package, which pulls in video
decoding, the Hugging Face hub and `datasets`, none of which a state-only import needs; a
saved Hugging Face dataset (imitation's `save`) is Arrow stream files, which pyarrow reads."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.settings import ImportDemosSettings
from bco.types import RecordedEpisode


def parquet_schema(path: Path) -> pa.Schema:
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
            lengths = pc.list_value_length(col).to_numpy(zero_copy_only=False)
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


def _rows_table(table: pa.Table, path: Path, s: ImportDemosSettings) -> list[RecordedEpisode]:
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
        t = len(rows) - 1
        out.append(
            RecordedEpisode(
                obs[rows],
                None if actions is None else actions[rows[:t]],
                None if rewards is None else rewards[rows[:t]].astype(np.float64),
                terminated=False,
            )
        )
    return out


def read_table(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
    """A parquet or CSV table with named columns, one row per frame."""
    return _rows_table(_table(path), path, s)


def read_lerobot(path: Path, env: EnvInfo, s: ImportDemosSettings) -> list[RecordedEpisode]:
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


def read_imitation_table(path: Path) -> list[RecordedEpisode]:
    """imitation's trajectories as a table (parquet, or its saved Hugging Face dataset): one row
    per trajectory, obs with its T + 1 states."""
    table = _arrow_folder(path) if path.is_dir() else _table(path)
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
