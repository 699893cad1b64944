"""The one module that declares artifact schemas and reads and writes them.

Tables are parquet with LeRobot-style column names and a JSON blob under the file-level
metadata key ``bco`` (schema name and version, environment, seed, parameters, input hashes).
Models are safetensors (never pickle: loading a shared model must not run its code) with their
description in the header. Every write goes to a temporary file that is renamed into place, so a
failed stage leaves no partial artifact behind.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.models import Architecture, Model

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


# --------------------------------------------------------------------------- writing helpers


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it into place only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_dir(path: Path | str) -> Iterator[Path]:
    """Yield a temporary folder beside `path`; it replaces `path` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
            os.replace(path, old / path.name)
            shutil.rmtree(old)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def write_json(path: Path | str, data: dict[str, Any] | list[Any]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_json(path: Path | str, what: str = "JSON") -> dict[str, Any]:
    path = require_file(path, what)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BcoError(f"{path}: not a valid {what} file ({exc})") from None
    if not isinstance(data, dict):
        raise BcoError(f"{path}: expected a JSON object in the {what} file")
    return data


def file_sha256(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def require_file(path: Path | str, what: str) -> Path:
    """The path, if it names an existing file; else a one-line error naming what was expected."""
    path = Path(path)
    if not path.is_file():
        raise BcoError(f"{path}: {what} file not found")
    return path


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


# --------------------------------------------------------------------------- reading helpers


@dataclass
class _Loaded:
    path: Path
    table: pa.Table
    meta: dict[str, Any]
    env: EnvInfo

    def ints(self, name: str) -> np.ndarray:
        return self.table.column(name).to_numpy().astype(np.int64)

    def bools(self, name: str) -> np.ndarray:
        return self.table.column(name).to_numpy().astype(bool)

    def floats(self, name: str) -> np.ndarray:
        values = self.table.column(name).to_numpy().astype(np.float32)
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
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError:
        raise BcoError(f"{path}: corrupt 'bco' metadata") from None
    found = meta.get("schema")
    if found != schema:
        raise BcoError(f"{path}: expected a {what} file ({schema}), found {found}")
    if meta.get("schema_version", 0) > SCHEMA_VERSION:
        raise BcoError(
            f"{path}: schema version {meta['schema_version']} is newer than this bco "
            f"understands ({SCHEMA_VERSION}); upgrade bco"
        )
    missing = [c for c in required if c not in table.column_names]
    if missing:
        raise BcoError(f"{path}: missing columns {missing} for a {what} file")
    env = EnvInfo.from_dict(meta["env"])
    return _Loaded(path, table, meta, env)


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


@dataclass
class Transitions:
    """Agent interactions (s, a, s', r) as gathered by exploration or by running a policy."""

    env: EnvInfo
    episode_index: np.ndarray
    frame_index: np.ndarray
    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    policy: list[str]  # which policy produced each row ("random", "bco-iteration-1", ...)
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.obs)

    def extend(self, more: Transitions) -> Transitions:
        """These transitions followed by `more` (same environment), episodes kept apart."""
        if more.env != self.env:
            raise BcoError(f"cannot append {more.env.env_id} transitions to {self.env.env_id}")
        offset = int(self.episode_index.max()) + 1 if len(self) else 0
        return Transitions(
            env=self.env,
            episode_index=np.concatenate([self.episode_index, more.episode_index + offset]),
            frame_index=np.concatenate([self.frame_index, more.frame_index]),
            obs=np.concatenate([self.obs, more.obs]),
            actions=np.concatenate([self.actions, more.actions]),
            next_obs=np.concatenate([self.next_obs, more.next_obs]),
            rewards=np.concatenate([self.rewards, more.rewards]),
            terminated=np.concatenate([self.terminated, more.terminated]),
            truncated=np.concatenate([self.truncated, more.truncated]),
            policy=[*self.policy, *more.policy],
            meta=dict(self.meta),
        )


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
    return Transitions(
        env=f.env,
        episode_index=f.ints("episode_index"),
        frame_index=f.ints("frame_index"),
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


@dataclass
class Demos:
    """State-only demonstrations: one row per visited state, episodes in order.

    Transition i of an episode is (frame i, frame i+1). The flags mark an episode's last frame.
    """

    env: EnvInfo
    episode_index: np.ndarray
    frame_index: np.ndarray
    obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_episodes(self) -> int:
        return len(np.unique(self.episode_index))

    def first_episodes(self, n: int, source: str = "demos") -> Demos:
        """The first n demonstrated trajectories (in file order), for runs over demo counts."""
        episodes = list(dict.fromkeys(self.episode_index.tolist()))
        if not 0 < n <= len(episodes):
            raise BcoError(
                f"{source}: asked for {n} demo trajectories, the file has {len(episodes)}"
            )
        keep = np.isin(self.episode_index, episodes[:n])
        return Demos(
            env=self.env,
            episode_index=self.episode_index[keep],
            frame_index=self.frame_index[keep],
            obs=self.obs[keep],
            terminated=self.terminated[keep],
            truncated=self.truncated[keep],
            meta={**self.meta, "episodes_used": n},
        )

    def transition_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Row numbers (t, t+1) of every consecutive pair of frames inside one episode."""
        same = (self.episode_index[1:] == self.episode_index[:-1]) & (
            self.frame_index[1:] == self.frame_index[:-1] + 1
        )
        first = np.flatnonzero(same)
        return first, first + 1


@dataclass
class DemoActions:
    """The demonstrator's true actions, withheld from every BCO stage (audits and BC only)."""

    env: EnvInfo
    episode_index: np.ndarray
    frame_index: np.ndarray  # the action taken in this frame, leading to frame + 1
    actions: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def at(self, episode_index: np.ndarray, frame_index: np.ndarray, what: str) -> np.ndarray:
        """The true action taken in each given (episode, frame); `what` names those rows."""
        key = {
            (int(e), int(f)): i
            for i, (e, f) in enumerate(zip(self.episode_index, self.frame_index, strict=True))
        }
        try:
            rows = [key[(int(e), int(f))] for e, f in zip(episode_index, frame_index, strict=True)]
        except KeyError as exc:
            raise BcoError(f"{what} (episode, frame) {exc} has no true action") from None
        return self.actions[np.array(rows, dtype=np.int64)]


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


def read_demos(path: Path | str) -> Demos:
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
    if len(demos.transition_rows()[0]) == 0:
        raise BcoError(f"{f.path}: the demonstrations hold no transition (episodes of one frame)")
    return demos


def write_demo_actions(path: Path | str, a: DemoActions) -> None:
    columns = {
        "episode_index": pa.array(a.episode_index.astype(np.int64)),
        "frame_index": pa.array(a.frame_index.astype(np.int64)),
        "action": _action_array(a.actions, a.env),
    }
    _write_table(path, columns, _meta(DEMO_ACTIONS, a.env, a.meta))


def read_demo_actions(path: Path | str) -> DemoActions:
    f = _load(path, DEMO_ACTIONS, ["episode_index", "frame_index", "action"])
    return DemoActions(
        env=f.env,
        episode_index=f.ints("episode_index"),
        frame_index=f.ints("frame_index"),
        actions=f.actions(),
        meta=f.meta,
    )


# --------------------------------------------------------------------------- inferred actions


@dataclass
class InferredActions:
    """The audit file: per demonstrated transition, the action the inverse model inferred."""

    env: EnvInfo
    episode_index: np.ndarray
    frame_index: np.ndarray
    obs: np.ndarray
    next_obs: np.ndarray
    actions: np.ndarray
    probs: np.ndarray | None  # discrete: softmax over actions
    std: np.ndarray | None  # continuous: the model's standard deviation per dimension
    confidence: np.ndarray
    bco_iteration: int
    model_sha256: str
    meta: dict[str, Any] = field(default_factory=dict)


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
    discrete = f.env.action_space.is_discrete
    extra = "action.probs" if discrete else "action.std"
    if extra not in f.table.column_names:
        raise BcoError(f"{f.path}: missing column {extra!r}")
    k = f.env.action_space.dim
    return InferredActions(
        env=f.env,
        episode_index=f.ints("episode_index"),
        frame_index=f.ints("frame_index"),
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


@dataclass
class EpisodeReturns:
    env: EnvInfo
    seeds: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    episodes: list[Any] = field(default_factory=list)  # the rollouts themselves, not written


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
        returns=f.table.column("return").to_numpy().astype(np.float64),
        lengths=f.ints("length"),
        meta=f.meta,
    )


# --------------------------------------------------------------------------- BCO(alpha) iterations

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


def write_iterations(
    path: Path | str, env: EnvInfo, rows: list[dict[str, Any]], meta: dict
) -> None:
    """One row per BCO(alpha) iteration (iteration 0 is BCO(0) on the same demos)."""
    columns = {
        name: pa.array([row[name] for row in rows], type=kind)
        for name, kind in ITERATION_COLUMNS.items()
    }
    _write_table(path, columns, _meta(ITERATIONS, env, meta))


def read_iterations(path: Path | str) -> list[dict[str, Any]]:
    f = _load(path, ITERATIONS, list(ITERATION_COLUMNS))
    return f.table.select(list(ITERATION_COLUMNS)).to_pylist()


# --------------------------------------------------------------------------- models

MODEL_FORMAT = "bco.model"


def write_model(path: Path | str, m: Model) -> None:
    """Save weights as safetensors; the description lives in the header as JSON."""
    data = model_bytes(m)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def model_sha256(m: Model) -> str:
    """The sha256 the model's file would have: identifies models that exist only in memory."""
    return hashlib.sha256(model_bytes(m)).hexdigest()


def model_bytes(m: Model) -> bytes:
    """The model file's content: safetensors weights with a JSON description in the header."""
    tensors: dict[str, np.ndarray] = {
        "input.mean": m.input_mean.astype(np.float32),
        "input.std": m.input_std.astype(np.float32),
    }
    for i, (w, b) in enumerate(m.layers):
        tensors[f"layers.{i}.weight"] = np.ascontiguousarray(w, dtype=np.float32)
        tensors[f"layers.{i}.bias"] = np.ascontiguousarray(b, dtype=np.float32)
    if m.log_std is not None:
        tensors["head.log_std"] = m.log_std.astype(np.float32)
    header = {
        "format": MODEL_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "producer": f"bco {__version__}",
        "role": m.role,
        "env": m.env.to_dict(),
        "architecture": {
            "hidden": list(m.architecture.hidden),
            "activation": m.architecture.activation,
        },
        "input_kind": m.input_kind,
        "input_indices": list(m.input_indices),
        "input_clip": m.input_clip,
        "n_layers": len(m.layers),
        "info": m.info,
    }
    return save(tensors, metadata={"bco": json.dumps(header, sort_keys=True)})


def read_model(path: Path | str, role: str | None = None) -> Model:
    """Load a model without executing anything from the file; refuse anything else."""
    path = require_file(path, "model")
    try:
        with safe_open(str(path), framework="numpy") as f:
            raw = (f.metadata() or {}).get("bco")
            tensors = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open API)
    except (SafetensorError, OSError, ValueError) as exc:
        raise BcoError(
            f"{path}: not a bco model (safetensors) file ({exc}); pickles are never loaded"
        ) from None
    if raw is None:
        raise BcoError(f"{path}: a safetensors file without bco metadata, not a bco model")
    header = json.loads(raw)
    if header.get("format") != MODEL_FORMAT:
        raise BcoError(f"{path}: not a bco model (format {header.get('format')!r})")
    if role is not None and header["role"] != role:
        raise BcoError(f"{path}: expected a {role.replace('_', ' ')}, found a {header['role']}")
    try:
        layers = [
            (tensors[f"layers.{i}.weight"], tensors[f"layers.{i}.bias"])
            for i in range(int(header["n_layers"]))
        ]
        model = Model(
            role=header["role"],
            env=EnvInfo.from_dict(header["env"]),
            architecture=Architecture(
                hidden=tuple(header["architecture"]["hidden"]),
                activation=header["architecture"]["activation"],
            ),
            input_kind=header["input_kind"],
            input_indices=tuple(int(i) for i in header["input_indices"]),
            input_mean=tensors["input.mean"],
            input_std=tensors["input.std"],
            layers=layers,
            log_std=tensors.get("head.log_std"),
            input_clip=header.get("input_clip"),
            info=header.get("info", {}),
        )
    except KeyError as exc:
        raise BcoError(f"{path}: bco model is missing {exc}") from None
    if model.layers[0][0].shape[1] != model.input_dim:
        raise BcoError(f"{path}: first layer does not match the declared input features")
    bad = [i for i in model.input_indices if not 0 <= i < model.env.obs_dim]
    if bad:
        raise BcoError(
            f"{path}: agent-specific indices {bad} do not exist in its "
            f"{model.env.obs_dim}-dim observation"
        )
    n_in = model.input_dim
    for name, value in (("input.mean", model.input_mean), ("input.std", model.input_std)):
        if value.shape != (n_in,):
            raise BcoError(f"{path}: normalisation {name} has shape {value.shape}, not ({n_in},)")
        if not np.isfinite(value).all():
            raise BcoError(f"{path}: normalisation {name} holds NaN or infinite values")
    if not (model.input_std > 0).all():
        raise BcoError(f"{path}: normalisation input.std has values <= 0")
    return model


def check_model_fits(model: Model, env: EnvInfo, data_path: Path | str, what: str) -> None:
    """Refuse to apply a model to data from another environment, with what differs."""
    diffs = []
    if model.env.env_id != env.env_id:
        diffs.append(f"environment {model.env.env_id} vs {env.env_id}")
    if model.env.env_kwargs != env.env_kwargs:
        diffs.append(f"environment kwargs {model.env.env_kwargs} vs {env.env_kwargs}")
    if model.env.obs_dim != env.obs_dim:
        diffs.append(f"observation size {model.env.obs_dim} vs {env.obs_dim}")
    if model.env.action_space != env.action_space:
        diffs.append(
            f"action space {model.env.action_space.to_dict()} vs {env.action_space.to_dict()}"
        )
    if diffs:
        raise BcoError(f"the {what} does not fit {data_path}: " + "; ".join(diffs))
