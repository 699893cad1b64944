"""MCAP in and out: the log format robotics people already record in, and Foxglove opens.

Out: one topic per stream (/state, /action, /reward), JSON messages described by jsonschema
schemas, log times on a real clock (the recording start plus the environment's time step per
frame, episodes back to back), and no path of the writer's machine in any metadata. In:
state-only demonstrations from any JSON-encoded topic, the state built from named fields and
split into episodes by an episode field or by gaps in time (bco.io.datasets). It writes
atomically.
"""

from __future__ import annotations

import json
import os
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io import tables
from bco.io.files import atomic_path, file_sha256, require_file
from bco.io.tables import check_finite
from bco.types import Episode

STATE_TOPIC, ACTION_TOPIC, REWARD_TOPIC = "/state", "/action", "/reward"
PROFILE = "bco"
# The reproducible-builds convention: a fixed recording start (seconds since the epoch) makes an
# export byte-for-byte reproducible; without it the recording starts when the file is written.
START_VARIABLE = "SOURCE_DATE_EPOCH"


@dataclass
class Stream:
    """Rows to log: (episode, frame) per row and the values of each topic."""

    env: EnvInfo
    episode_index: np.ndarray
    frame_index: np.ndarray
    states: np.ndarray  # (n, obs_dim)
    actions: np.ndarray | None = None  # (n,) or (n, act_dim); None for state-only demos
    rewards: np.ndarray | None = None
    acted: np.ndarray | None = None  # rows that have an action and reward (None: all)
    uncertainty: dict[str, np.ndarray] | None = None  # an audit's per-action confidence or std


def stream_of(path: Path | str) -> Stream:
    """What a bco parquet file has to log: states, and actions and rewards where it has them."""
    schema = tables.schema_of(path)
    if schema == tables.EXPLORATION:
        t = tables.read_transitions(path)
        return _with_final_states(
            t.env, t.episode_index, t.frame_index, t.obs, t.next_obs, t.actions, t.rewards
        )
    if schema == tables.DEMOS:
        d = tables.read_demos(path)
        return Stream(d.env, d.episode_index, d.frame_index, d.obs)
    if schema == tables.INFERRED:
        x = tables.read_inferred(path)
        stream = _with_final_states(
            x.env, x.episode_index, x.frame_index, x.obs, x.next_obs, x.actions
        )
        uncertainty = {"confidence": x.confidence}
        if x.probs is not None:
            uncertainty["probs"] = x.probs
        if x.std is not None:
            uncertainty["std"] = x.std
        stream.uncertainty = {k: _on_acted_rows(v, stream.acted) for k, v in uncertainty.items()}
        return stream
    raise BcoError(f"{path}: a {schema} file has no states to export; use transitions or demos")


def episodes_stream(env: EnvInfo, episodes: Sequence[Episode]) -> Stream:
    """Rollout episodes (every visited state; actions and rewards where one was taken)."""
    ep = np.concatenate([np.full(e.length + 1, i) for i, e in enumerate(episodes)])
    frame = np.concatenate([np.arange(e.length + 1) for e in episodes])
    states = np.concatenate([e.obs for e in episodes])
    acted = frame < np.concatenate([np.full(e.length + 1, e.length) for e in episodes])
    actions = _on_acted_rows(np.concatenate([e.actions for e in episodes]), acted)
    rewards = _on_acted_rows(np.concatenate([e.rewards for e in episodes]), acted)
    return Stream(env, ep, frame, states, actions, rewards, acted)


def _with_final_states(
    env: EnvInfo,
    episode_index: np.ndarray,
    frame_index: np.ndarray,
    obs: np.ndarray,
    next_obs: np.ndarray,
    actions: np.ndarray,
    rewards: np.ndarray | None = None,
) -> Stream:
    """Transitions (s, a, s') as states: each episode's rows, then its final state s' (one
    frame later, with no action), as demos and evaluations log them."""
    last = np.concatenate([episode_index[1:] != episode_index[:-1], [True]])
    at = np.flatnonzero(last) + 1  # insert after each episode's last row
    acted = np.insert(np.ones(len(obs), bool), at, False)
    return Stream(
        env,
        np.insert(episode_index, at, episode_index[last]),
        np.insert(frame_index, at, frame_index[last] + 1),
        np.insert(obs, at, next_obs[last], axis=0),
        _on_acted_rows(actions, acted),
        None if rewards is None else _on_acted_rows(rewards, acted),
        acted,
    )


def _on_acted_rows(values: np.ndarray, acted: np.ndarray | None) -> np.ndarray:
    """Per-transition values spread over a stream's rows (zeros where no action was taken)."""
    if acted is None:
        return values
    out = np.zeros((len(acted), *values.shape[1:]), dtype=values.dtype)
    out[acted] = values
    return out


def _schema(title: str, value: dict[str, Any]) -> bytes:
    return json.dumps(
        {
            "title": title,
            "type": "object",
            "properties": {
                "episode": {"type": "integer"},
                "frame": {"type": "integer"},
                **value,
            },
            "required": ["episode", "frame", *value],
        }
    ).encode()


def recording_start() -> int:
    """The recording start, in nanoseconds since the epoch: $SOURCE_DATE_EPOCH, else now."""
    fixed = os.environ.get(START_VARIABLE)
    if fixed is None:
        return time.time_ns()
    try:
        return int(fixed) * 1_000_000_000
    except ValueError:
        raise BcoError(f"{START_VARIABLE}={fixed!r}: expected whole seconds since 1970") from None


def _source(source: Path) -> dict[str, str]:
    """The file a log was made from, by name and content hash: never its path on this machine."""
    return {"source": source.name, "source_sha256": file_sha256(source)}


def write_mcap(path: Path | str, stream: Stream, source: Path, writer_name: str) -> None:
    """Log a stream as MCAP; log time = start + (frames of earlier episodes + frame) x dt."""
    from mcap.writer import Writer

    env = stream.env
    vector = {"type": "array", "items": {"type": "number"}}
    schemas = {STATE_TOPIC: ("bco.State", {"state": vector})}
    if stream.actions is not None:
        kind = {"type": "integer"} if env.action_space.is_discrete else vector
        uncertainty = {
            name: vector if values.ndim > 1 else {"type": "number"}
            for name, values in (stream.uncertainty or {}).items()
        }
        schemas[ACTION_TOPIC] = ("bco.Action", {"action": kind, **uncertainty})
    if stream.rewards is not None:
        schemas[REWARD_TOPIC] = ("bco.Reward", {"reward": {"type": "number"}})
    start = recording_start()
    times = start + _log_times(stream.episode_index, stream.frame_index, env.dt)
    origin = {**_source(source), "writer": writer_name}
    with atomic_path(path) as tmp, tmp.open("wb") as f:
        writer = Writer(f)
        writer.start(profile=PROFILE, library=f"bco {__version__}")
        channels = {}
        for topic, (name, props) in schemas.items():
            schema_id = writer.register_schema(
                name=name, encoding="jsonschema", data=_schema(name, props)
            )
            channels[topic] = writer.register_channel(
                topic=topic,
                message_encoding="json",
                schema_id=schema_id,
                metadata={"env_id": env.env_id, "dt": str(env.dt), **origin},
            )
        writer.add_metadata(
            "bco",
            {"env": json.dumps(env.to_dict()), "recording_start_ns": str(start), **origin},
        )
        for i, t in enumerate(times):
            head = {"episode": int(stream.episode_index[i]), "frame": int(stream.frame_index[i])}
            messages = {STATE_TOPIC: {**head, "state": stream.states[i].tolist()}}
            acted = stream.acted is None or bool(stream.acted[i])  # not an episode's final state
            if acted and stream.actions is not None:
                action = {"action": np.asarray(stream.actions[i]).tolist()}
                for name, values in (stream.uncertainty or {}).items():
                    action[name] = np.asarray(values[i], dtype=np.float64).tolist()
                messages[ACTION_TOPIC] = {**head, **action}
            if acted and stream.rewards is not None:
                messages[REWARD_TOPIC] = {**head, "reward": float(stream.rewards[i])}
            for topic, msg in messages.items():
                writer.add_message(
                    channel_id=channels[topic],
                    log_time=int(t),
                    publish_time=int(t),
                    data=json.dumps(msg).encode(),
                    sequence=i,
                )
        writer.finish()


def _log_times(episodes: np.ndarray, frames: np.ndarray, dt: float) -> np.ndarray:
    """Nanoseconds on one clock: each episode starts one step after the previous one ended."""
    starts: dict[int, int] = {}
    offset = 0
    for e in dict.fromkeys(episodes.tolist()):
        starts[e] = offset
        offset += int(frames[episodes == e].max()) + 2
    steps = np.array([starts[int(e)] for e in episodes]) + frames
    return np.round(steps * dt * 1e9).astype(np.int64)


def read_mcap_states(
    path: Path | str,
    topic: str = STATE_TOPIC,
    fields: Sequence[str] = ("state",),
    episode_field: str | None = "episode",
    split_gap: float = 0.0,
) -> list[np.ndarray]:
    """Each episode's states, in time order, from JSON messages on `topic`.

    The state is the concatenation of `fields` (numbers or lists of numbers, dotted paths into
    nested objects allowed). Episodes come from `episode_field`, or, if that is None, start
    wherever consecutive log times are more than `split_gap` seconds apart.
    """
    path = require_file(path, "MCAP")
    states, episodes, times = _read_messages(path, topic, fields, episode_field)
    if not states:
        raise BcoError(f"{path}: no messages on topic {topic!r}")
    obs = np.asarray(states, dtype=np.float64)
    check_finite(path, topic, obs)
    t = np.asarray(times, dtype=np.int64)
    if episode_field is not None:
        ep = np.asarray(episodes, dtype=np.int64)
    else:
        if split_gap <= 0:
            raise BcoError("say how to split episodes: an episode field, or a gap in seconds")
        new = np.concatenate([[True], np.diff(t) > split_gap * 1e9])
        ep = np.cumsum(new) - 1
    order = np.lexsort((t, ep))  # by episode, then time
    ep, obs = ep[order], obs[order]
    return [obs[ep == e] for e in np.unique(ep)]


def _read_messages(
    path: Path, topic: str, fields: Sequence[str], episode_field: str | None
) -> tuple[list[list[float]], list[int], list[int]]:
    """Each message's state, episode number (if `episode_field`) and log time, in file order."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from zstandard import ZstdError

    states: list[list[float]] = []
    episodes: list[int] = []
    times: list[int] = []
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            decoders: dict[int, Any] = {}
            for schema, channel, message in reader.iter_messages(topics=[topic]):
                encoding = channel.message_encoding
                msg = _decoded(path, topic, schema, encoding, message.data, decoders)
                states.append(_state_of(msg, fields, path))
                if len(states[-1]) != len(states[0]):
                    raise BcoError(
                        f"{path}: {topic} message {len(states)} gives a {len(states[-1])}-dim "
                        f"state, the first gave {len(states[0])}: every state needs one length"
                    )
                if episode_field is not None:
                    if episode_field not in msg:
                        raise BcoError(
                            f"{path}: a {topic} message has no field {episode_field!r}; "
                            "pass --episode-field or --split-gap"
                        )
                    episodes.append(int(msg[episode_field]))
                times.append(int(message.log_time))
    except (McapError, ValueError, OSError, EOFError, struct.error, ZstdError) as exc:
        # A garbled compressed chunk fails inside the decompressor (zstandard or lz4), which
        # raises its own error types rather than McapError.
        reason = str(exc) or f"{type(exc).__name__}: truncated or corrupt"
        raise BcoError(f"{path}: not a readable MCAP file ({reason})") from None
    return states, episodes, times


def _decoded(
    path: Path, topic: str, schema: Any, encoding: str, data: bytes, decoders: dict[int, Any]
) -> dict[str, Any]:
    """One message as a mapping of its fields: JSON, or ROS 2's CDR decoded by mcap-ros2-support
    (the MCAP project's own decoder for ros2msg schemas) from the schema the file carries; one
    decoder per schema, kept in `decoders`."""
    if encoding == "json":
        msg = json.loads(data)
        if not isinstance(msg, dict):
            raise BcoError(f"{path}: a {topic} message is not a JSON object")
        return msg
    if encoding == "cdr" and schema is not None and schema.encoding == "ros2msg":
        from mcap_ros2.decoder import DecoderFactory, McapROS2DecodeError

        try:
            if schema.id not in decoders:
                decoders[schema.id] = DecoderFactory().decoder_for(encoding, schema)
            return _fields(decoders[schema.id](data))
        except (McapROS2DecodeError, ValueError, IndexError, struct.error) as exc:
            raise BcoError(f"{path}: a {topic} message cannot be decoded as CDR ({exc})") from None
    raise BcoError(
        f"{path}: topic {topic} is {encoding}-encoded; bco imports JSON messages and ROS 2 "
        "(cdr with a ros2msg schema)"
    )


def _fields(value: Any) -> Any:
    """A decoded ROS 2 message (slotted objects, nested) as plain dicts and lists."""
    if hasattr(value, "__slots__"):
        return {name: _fields(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, list | tuple):
        return [_fields(v) for v in value]
    return value


def _state_of(msg: dict[str, Any], fields: Sequence[str], path: Path) -> list[float]:
    out: list[float] = []
    for name in fields:
        value: Any = msg
        for part in name.split("."):
            if not isinstance(value, dict) or part not in value:
                raise BcoError(f"{path}: a message has no field {name!r} (fields: {sorted(msg)})")
            value = value[part]
        values = value if isinstance(value, list) else [value]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            raise BcoError(
                f"{path}: field {name!r} is not a number or a flat list of numbers "
                "(for a nested field, name its parts: --fields arm.joints,arm.target)"
            )
        out.extend(float(v) for v in values)
    return out
