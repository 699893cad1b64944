"""The parquet codec: bco's table schemas, and reading and writing them.

Tables are parquet with LeRobot-style column names and a JSON blob under the file-level
metadata key ``bco`` (schema name and version, environment, seed, parameters, input hashes).
Reading checks the schema name and version, the columns, their widths against the environment,
and refuses NaN or infinite values.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io.files import atomic_path, require_file
from bco.io.schemas import TableMeta, validated
from bco.types import (
    DemoActions,
    Demos,
    EpisodeReturns,
    InferredActions,
    IterationRecord,
    Transitions,
)

SCHEMA_VERSION = 1
META_KEY = b"bco"

# Schema names, one per kind of table.
EXPLORATION = "bco.transitions"
DEMOS = "bco.demos"
DEMO_ACTIONS = "bco.demo_actions"
INFERRED = "bco.inferred_actions"
RETURNS = "bco.episode_returns"
ITERATIONS = "bco.improve_iterations"

OBS = "observation.state"
NEXT_OBS = "next.observation.state"


def _vectors(a: np.ndarray) -> pa.FixedSizeListArray:
    a = np.ascontiguousarray(a, dtype=np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(a.reshape(-1)), a.shape[1])


def _action_array(actions: np.ndarray, env: EnvInfo) -> pa.Array:
    if env.action_space.is_discrete:
        return pa.array(np.asarray(actions, dtype=np.int64))
    return _vectors(np.asarray(actions, dtype=np.float32).reshape(len(actions), -1))


def _write_table(path: Path | str, columns: dict[str, pa.Array], meta: dict[str, Any]) -> None:
    table = pa.table(columns)
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def _meta(schema: str, env: EnvInfo, extra: dict[str, Any]) -> dict[str, Any]:
    return {
        "schema": schema,
        "schema_version": SCHEMA_VERSION,
        "producer": f"bco {__version__}",
        "env": env.to_dict(),
        **extra,
    }


@dataclass
class _Loaded:
    path: Path
    table: pa.Table
    meta: dict[str, Any]
    env: EnvInfo

    def _plain(self, name: str, kind: str, test: Any) -> pa.Array:
        col = self.table.column(name).combine_chunks()
        if pa.types.is_dictionary(col.type) or not test(col.type):
            raise BcoError(f"{self.path}: column {name!r} must hold {kind}, found {col.type}")
        if col.null_count:
            raise BcoError(f"{self.path}: column {name!r} has {col.null_count} missing values")
        return col

    def ints(self, name: str) -> np.ndarray:
        col = self._plain(name, "integers", pa.types.is_integer)
        return col.to_numpy().astype(np.int64)

    def bools(self, name: str) -> np.ndarray:
        return self._plain(name, "booleans", pa.types.is_boolean).to_numpy(zero_copy_only=False)

    def floats(self, name: str, dtype: Any = np.float32) -> np.ndarray:
        col = self._plain(
            name, "numbers", lambda t: pa.types.is_floating(t) or pa.types.is_integer(t)
        )
        values = col.to_numpy(zero_copy_only=False).astype(dtype)
        check_finite(self.path, name, values)
        return values

    def vectors(self, name: str, width: int | None = None) -> np.ndarray:
        col = self.table.column(name).combine_chunks()
        if not pa.types.is_fixed_size_list(col.type):
            raise BcoError(f"{self.path}: column {name!r} must be a fixed-size list of floats")
        if col.null_count:
            raise BcoError(f"{self.path}: column {name!r} has {col.null_count} missing values")
        size = col.type.list_size
        if width is not None and size != width:
            raise BcoError(
                f"{self.path}: column {name!r} has {size} values per row, but "
                f"{self.env.env_id} needs {width}"
            )
        values = col.flatten().to_numpy(zero_copy_only=False).astype(np.float32)
        values = values.reshape(-1, size)
        check_finite(self.path, name, values)
        return values

    def actions(self, name: str = "action") -> np.ndarray:
        if self.env.action_space.is_discrete:
            a = self.ints(name)
            n = self.env.action_space.n
            if len(a) and (a.min() < 0 or a.max() >= n):
                raise BcoError(f"{self.path}: actions outside 0..{n - 1} for {self.env.env_id}")
            return a
        return self.vectors(name, self.env.action_space.dim)


def check_finite(path: Path, name: str, values: np.ndarray) -> None:
    """Refuse NaN or infinite values, naming the column and the first bad rows."""
    bad = ~np.isfinite(values)
    if bad.any():
        rows = np.flatnonzero(bad.reshape(len(values), -1).any(axis=1))
        raise BcoError(
            f"{path}: column {name!r} has NaN or infinite values in {len(rows)} rows "
            f"(first at row {rows[0]}); fix or drop those rows"
        )


def _load(path: Path | str, schema: str, required: list[str]) -> _Loaded:
    what = schema.removeprefix("bco.").replace("_", " ")
    path = require_file(path, what)
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise BcoError(f"{path}: not a readable parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise BcoError(f"{path}: not a bco artifact (no 'bco' metadata); expected a {what} file")
    meta = _metadata(raw, path)
    found = meta.get("schema")
    if found != schema:
        raise BcoError(f"{path}: expected a {what} file ({schema}), found {found}")
    declared = validated(TableMeta, meta, path, "bco metadata")
    if declared.schema_version > SCHEMA_VERSION:
        raise BcoError(
            f"{path}: schema version {declared.schema_version} is newer than this bco "
            f"understands ({SCHEMA_VERSION}); upgrade bco"
        )
    missing = [c for c in required if c not in table.column_names]
    if missing:
        raise BcoError(f"{path}: missing columns {missing} for a {what} file")
    env = EnvInfo.from_dict(meta["env"])
    return _Loaded(path, table, meta, env)


def _metadata(raw: bytes, path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise BcoError(f"{path}: corrupt 'bco' metadata (not JSON)") from None
    if not isinstance(meta, dict):
        raise BcoError(f"{path}: 'bco' metadata must be a JSON object, found {type(meta).__name__}")
    return meta


def check_frames(path: Path, episode_index: np.ndarray, frame_index: np.ndarray, what: str) -> None:
    """Each episode's rows are contiguous and numbered 0, 1, 2, ... in file order."""
    if len(episode_index) == 0:
        raise BcoError(f"{path}: the {what} file has no rows")
    starts = np.flatnonzero(np.concatenate([[True], episode_index[1:] != episode_index[:-1]]))
    episodes = episode_index[starts]
    if len(np.unique(episodes)) != len(episodes):
        again = episodes[np.flatnonzero(np.unique(episodes, return_counts=True)[1] > 1)[0]]
        raise BcoError(
            f"{path}: the rows of episode {int(again)} are not contiguous (or the episode "
            "index repeats); sort the rows by episode, then frame"
        )
    expected = np.arange(len(frame_index)) - np.repeat(starts, np.diff([*starts, len(frame_index)]))
    wrong = np.flatnonzero(frame_index != expected)
    if len(wrong):
        row = int(wrong[0])
        raise BcoError(
            f"{path}: episode {int(episode_index[row])} has frame {int(frame_index[row])} at "
            f"row {row} where frame {int(expected[row])} belongs; frames must run 0, 1, 2, ... "
            "in file order (duplicated or shuffled rows?)"
        )


def schema_of(path: Path | str) -> str:
    """The bco schema name of a parquet artifact, read from its metadata alone."""
    path = require_file(path, "parquet")
    try:
        raw = (pq.read_schema(path).metadata or {}).get(META_KEY)
    except (pa.ArrowInvalid, OSError) as exc:
        raise BcoError(f"{path}: not a readable parquet file ({exc})") from None
    if raw is None:
        raise BcoError(f"{path}: not a bco artifact (no 'bco' metadata)")
    return str(json.loads(raw).get("schema"))


# --------------------------------------------------------------------------- transitions


_TRANSITION_COLUMNS = [
    "episode_index",
    "frame_index",
    "index",
    "timestamp",
    OBS,
    "action",
    NEXT_OBS,
    "next.reward",
    "next.terminated",
    "next.truncated",
    "policy",
]


def write_transitions(path: Path | str, t: Transitions) -> None:
    columns = {
        "episode_index": pa.array(t.episode_index.astype(np.int64)),
        "frame_index": pa.array(t.frame_index.astype(np.int64)),
        "index": pa.array(np.arange(len(t), dtype=np.int64)),
        "timestamp": pa.array((t.frame_index * t.env.dt).astype(np.float32)),
        OBS: _vectors(t.obs),
        "action": _action_array(t.actions, t.env),
        NEXT_OBS: _vectors(t.next_obs),
        "next.reward": pa.array(t.rewards.astype(np.float32)),
        "next.terminated": pa.array(t.terminated.astype(bool)),
        "next.truncated": pa.array(t.truncated.astype(bool)),
        "policy": pa.array(t.policy, pa.string()).dictionary_encode(),
    }
    _write_table(path, columns, _meta(EXPLORATION, t.env, t.meta))


def read_transitions(path: Path | str) -> Transitions:
    f = _load(path, EXPLORATION, _TRANSITION_COLUMNS)
    d = f.env.obs_dim
    episodes, frames = f.ints("episode_index"), f.ints("frame_index")
    check_frames(f.path, episodes, frames, "transitions")
    return Transitions(
        env=f.env,
        episode_index=episodes,
        frame_index=frames,
        obs=f.vectors(OBS, d),
        actions=f.actions(),
        next_obs=f.vectors(NEXT_OBS, d),
        rewards=f.floats("next.reward"),
        terminated=f.bools("next.terminated"),
        truncated=f.bools("next.truncated"),
        policy=[str(p) for p in f.table.column("policy").to_pylist()],
        meta=f.meta,
    )


# --------------------------------------------------------------------------- demonstrations


_DEMO_COLUMNS = [
    "episode_index",
    "frame_index",
    "index",
    "timestamp",
    OBS,
    "terminated",
    "truncated",
]


def write_demos(path: Path | str, d: Demos) -> None:
    columns = {
        "episode_index": pa.array(d.episode_index.astype(np.int64)),
        "frame_index": pa.array(d.frame_index.astype(np.int64)),
        "index": pa.array(np.arange(len(d.obs), dtype=np.int64)),
        "timestamp": pa.array((d.frame_index * d.env.dt).astype(np.float32)),
        OBS: _vectors(d.obs),
        "terminated": pa.array(d.terminated.astype(bool)),
        "truncated": pa.array(d.truncated.astype(bool)),
    }
    _write_table(path, columns, _meta(DEMOS, d.env, d.meta))


def read_demos(path: Path | str, episodes: int = 0) -> Demos:
    """The demos file; with `episodes`, its first that many trajectories (0: all)."""
    f = _load(path, DEMOS, _DEMO_COLUMNS)
    demos = Demos(
        env=f.env,
        episode_index=f.ints("episode_index"),
        frame_index=f.ints("frame_index"),
        obs=f.vectors(OBS, f.env.obs_dim),
        terminated=f.bools("terminated"),
        truncated=f.bools("truncated"),
        meta=f.meta,
    )
    check_frames(f.path, demos.episode_index, demos.frame_index, "demos")
    if len(demos.transition_rows()[0]) == 0:
        raise BcoError(f"{f.path}: the demonstrations hold no transition (episodes of one frame)")
    return demos.first_episodes(episodes, str(path)) if episodes else demos


def write_demo_actions(path: Path | str, a: DemoActions) -> None:
    columns = {
        "episode_index": pa.array(a.episode_index.astype(np.int64)),
        "frame_index": pa.array(a.frame_index.astype(np.int64)),
        "action": _action_array(a.actions, a.env),
    }
    _write_table(path, columns, _meta(DEMO_ACTIONS, a.env, a.meta))


def read_demo_actions(path: Path | str) -> DemoActions:
    f = _load(path, DEMO_ACTIONS, ["episode_index", "frame_index", "action"])
    episodes, frames = f.ints("episode_index"), f.ints("frame_index")
    check_frames(f.path, episodes, frames, "demo actions")
    return DemoActions(
        env=f.env,
        episode_index=episodes,
        frame_index=frames,
        actions=f.actions(),
        meta=f.meta,
    )


# --------------------------------------------------------------------------- inferred actions


def write_inferred(path: Path | str, x: InferredActions) -> None:
    n = len(x.obs)
    columns: dict[str, pa.Array] = {
        "episode_index": pa.array(x.episode_index.astype(np.int64)),
        "frame_index": pa.array(x.frame_index.astype(np.int64)),
        "index": pa.array(np.arange(n, dtype=np.int64)),
        "timestamp": pa.array((x.frame_index * x.env.dt).astype(np.float32)),
        OBS: _vectors(x.obs),
        NEXT_OBS: _vectors(x.next_obs),
        "action": _action_array(x.actions, x.env),
    }
    if x.probs is not None:
        columns["action.probs"] = _vectors(x.probs)
    if x.std is not None:
        columns["action.std"] = _vectors(x.std)
    columns["confidence"] = pa.array(x.confidence.astype(np.float32))
    columns["bco_iteration"] = pa.array(np.full(n, x.bco_iteration, dtype=np.int64))
    meta = {**x.meta, "model_sha256": x.model_sha256, "bco_iteration": x.bco_iteration}
    _write_table(path, columns, _meta(INFERRED, x.env, meta))


def read_inferred(path: Path | str) -> InferredActions:
    required = ["episode_index", "frame_index", OBS, NEXT_OBS, "action", "confidence"]
    f = _load(path, INFERRED, [*required, "bco_iteration"])
    d = f.env.obs_dim
    episodes, frames = f.ints("episode_index"), f.ints("frame_index")
    check_frames(f.path, episodes, frames, "inferred actions")
    discrete = f.env.action_space.is_discrete
    extra = "action.probs" if discrete else "action.std"
    if extra not in f.table.column_names:
        raise BcoError(f"{f.path}: missing column {extra!r}")
    k = f.env.action_space.dim
    return InferredActions(
        env=f.env,
        episode_index=episodes,
        frame_index=frames,
        obs=f.vectors(OBS, d),
        next_obs=f.vectors(NEXT_OBS, d),
        actions=f.actions(),
        probs=f.vectors(extra, k) if discrete else None,
        std=None if discrete else f.vectors(extra, k),
        confidence=f.floats("confidence"),
        bco_iteration=int(f.meta.get("bco_iteration", 0)),
        model_sha256=str(f.meta.get("model_sha256", "")),
        meta=f.meta,
    )


# --------------------------------------------------------------------------- episode returns


def write_returns(path: Path | str, r: EpisodeReturns) -> None:
    columns = {
        "episode_index": pa.array(np.arange(len(r.returns), dtype=np.int64)),
        "seed": pa.array(r.seeds.astype(np.int64)),
        "return": pa.array(r.returns.astype(np.float64)),
        "length": pa.array(r.lengths.astype(np.int64)),
    }
    _write_table(path, columns, _meta(RETURNS, r.env, r.meta))


def read_returns(path: Path | str) -> EpisodeReturns:
    f = _load(path, RETURNS, ["episode_index", "seed", "return", "length"])
    return EpisodeReturns(
        env=f.env,
        seeds=f.ints("seed"),
        returns=f.floats("return", np.float64),
        lengths=f.ints("length"),
        meta=f.meta,
    )


# --------------------------------------------------------------------------- BCO(alpha) iterations

# Column types of IterationRecord's fields, in its order.
ITERATION_COLUMNS = {
    "iteration": pa.int64(),
    "post_demo_interactions": pa.int64(),
    "idm_samples": pa.int64(),
    "mean_return": pa.float64(),
    "stderr_return": pa.float64(),
    "normalized_score": pa.float64(),
    "idm_val_loss": pa.float64(),
    "changed_share": pa.float64(),
    "evaluation_interactions": pa.int64(),
}
assert list(ITERATION_COLUMNS) == list(IterationRecord.__dataclass_fields__)


def write_iterations(
    path: Path | str, env: EnvInfo, rows: list[IterationRecord], meta: dict[str, Any]
) -> None:
    """One row per BCO(alpha) iteration (iteration 0 is BCO(0) on the same demos)."""
    columns = {
        name: pa.array([getattr(row, name) for row in rows], type=kind)
        for name, kind in ITERATION_COLUMNS.items()
    }
    _write_table(path, columns, _meta(ITERATIONS, env, meta))


def read_iterations(path: Path | str) -> list[IterationRecord]:
    f = _load(path, ITERATIONS, list(ITERATION_COLUMNS))
    rows = f.table.select(list(ITERATION_COLUMNS)).to_pylist()
    return [IterationRecord(**row) for row in rows]
