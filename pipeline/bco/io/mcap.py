"""MCAP in and out: the log format robotics people already record in, and Foxglove opens.

Out: one topic per stream (/state, /action, /reward), JSON messages described by jsonschema
schemas, log times in nanoseconds from the environment's time step, episodes back to back on one
clock. In: state-only demonstrations from any JSON-encoded topic, the state built from named
fields and split into episodes by an episode field or by gaps in time. It writes atomically.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bco import __version__
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.io import tables
from bco.io.files import atomic_path, require_file
from bco.io.tables import check_finite
from bco.types import Demos, Episode

STATE_TOPIC, ACTION_TOPIC, REWARD_TOPIC = "/state", "/action", "/reward"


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


def stream_of(path: Path | str) -> Stream:
    """What a bco parquet file has to log: states, and actions and rewards where it has them."""
    schema = tables.schema_of(path)
    if schema == tables.EXPLORATION:
        t = tables.read_transitions(path)
        return Stream(t.env, t.episode_index, t.frame_index, t.obs, t.actions, t.rewards)
    if schema == tables.DEMOS:
        d = tables.read_demos(path)
        return Stream(d.env, d.episode_index, d.frame_index, d.obs)
    if schema == tables.INFERRED:
        x = tables.read_inferred(path)
        return Stream(x.env, x.episode_index, x.frame_index, x.obs, x.actions)
    raise BcoError(f"{path}: a {schema} file has no states to export; use transitions or demos")


def episodes_stream(env: EnvInfo, episodes: Sequence[Episode]) -> Stream:
    """Rollout episodes (every visited state; actions and rewards where one was taken)."""
    ep = np.concatenate([np.full(e.length + 1, i) for i, e in enumerate(episodes)])
    frame = np.concatenate([np.arange(e.length + 1) for e in episodes])
    states = np.concatenate([e.obs for e in episodes])
    shape = (len(ep),) if env.action_space.is_discrete else (len(ep), env.action_space.dim)
    actions = np.zeros(shape, dtype=np.int64 if env.action_space.is_discrete else np.float32)
    rewards = np.zeros(len(ep))
    acted = frame < np.concatenate([np.full(e.length + 1, e.length) for e in episodes])
    actions[acted] = np.concatenate([e.actions for e in episodes])
    rewards[acted] = np.concatenate([e.rewards for e in episodes])
    return Stream(env, ep, frame, states, actions, rewards, acted)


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
        }
    ).encode()


def write_mcap(path: Path | str, stream: Stream, source: str) -> None:
    """Log a stream as MCAP; log time = (frames of earlier episodes + frame) x dt, in ns."""
    from mcap.writer import Writer

    env = stream.env
    vector = {"type": "array", "items": {"type": "number"}}
    schemas = {STATE_TOPIC: ("bco.State", {"state": vector})}
    if stream.actions is not None:
        kind = {"type": "integer"} if env.action_space.is_discrete else vector
        schemas[ACTION_TOPIC] = ("bco.Action", {"action": kind})
    if stream.rewards is not None:
        schemas[REWARD_TOPIC] = ("bco.Reward", {"reward": {"type": "number"}})
    times = _log_times(stream.episode_index, stream.frame_index, env.dt)
    with atomic_path(path) as tmp, tmp.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="", library=f"bco {__version__}")
        channels = {}
        for topic, (name, props) in schemas.items():
            schema_id = writer.register_schema(
                name=name, encoding="jsonschema", data=_schema(name, props)
            )
            channels[topic] = writer.register_channel(
                topic=topic,
                message_encoding="json",
                schema_id=schema_id,
                metadata={"env_id": env.env_id, "dt": str(env.dt), "source": source},
            )
        writer.add_metadata("bco", {"env": json.dumps(env.to_dict()), "source": source})
        for i, t in enumerate(times):
            head = {"episode": int(stream.episode_index[i]), "frame": int(stream.frame_index[i])}
            messages = {STATE_TOPIC: {**head, "state": stream.states[i].tolist()}}
            acted = stream.acted is None or bool(stream.acted[i])  # not an episode's final state
            if acted and stream.actions is not None:
                messages[ACTION_TOPIC] = {**head, "action": np.asarray(stream.actions[i]).tolist()}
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


def read_demos_mcap(
    path: Path | str,
    env: EnvInfo,
    topic: str = STATE_TOPIC,
    fields: Sequence[str] = ("state",),
    episode_field: str | None = "episode",
    split_gap: float | None = None,
) -> Demos:
    """State-only demos from JSON messages on `topic`.

    The state is the concatenation of `fields` (numbers or lists of numbers, dotted paths into
    nested objects allowed). Episodes come from `episode_field`, or, if that is None, start
    wherever consecutive log times are more than `split_gap` seconds apart.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = require_file(path, "MCAP")
    states, episodes, times = [], [], []
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            for _schema_record, channel, message in reader.iter_messages(topics=[topic]):
                if channel.message_encoding != "json":
                    raise BcoError(
                        f"{path}: topic {topic} is {channel.message_encoding}-encoded; "
                        "only JSON messages can be imported"
                    )
                msg = json.loads(message.data)
                states.append(_state_of(msg, fields, path))
                if episode_field is not None:
                    if episode_field not in msg:
                        raise BcoError(
                            f"{path}: a {topic} message has no field {episode_field!r}; "
                            "pass --episode-field or --split-gap"
                        )
                    episodes.append(int(msg[episode_field]))
                times.append(int(message.log_time))
    except (McapError, ValueError, OSError, EOFError, struct.error) as exc:
        raise BcoError(f"{path}: not a readable MCAP file ({exc or type(exc).__name__})") from None
    if not states:
        raise BcoError(f"{path}: no messages on topic {topic!r}")
    obs = np.asarray(states, dtype=np.float32)
    if obs.shape[1] != env.obs_dim:
        raise BcoError(
            f"{path}: fields {list(fields)} give a {obs.shape[1]}-dim state, "
            f"{env.env_id} observes {env.obs_dim}"
        )
    check_finite(path, topic, obs)
    t = np.asarray(times, dtype=np.int64)
    if episode_field is not None:
        ep = np.asarray(episodes, dtype=np.int64)
    else:
        if split_gap is None:
            raise BcoError("say how to split episodes: an episode field, or a gap in seconds")
        new = np.concatenate([[True], np.diff(t) > split_gap * 1e9])
        ep = np.cumsum(new) - 1
    order = np.lexsort((t, ep))  # by episode, then time
    ep, t, obs = ep[order], t[order], obs[order]
    frame = np.zeros(len(ep), dtype=np.int64)
    for e in np.unique(ep):
        rows = np.flatnonzero(ep == e)
        frame[rows] = np.arange(len(rows))
    last = np.concatenate([ep[1:] != ep[:-1], [True]])
    return Demos(
        env=env,
        episode_index=ep,
        frame_index=frame,
        obs=obs,
        terminated=np.zeros(len(ep), dtype=bool),
        truncated=last,  # where the recording ends, not a terminal state
        meta={"source": str(path), "topic": topic, "fields": list(fields)},
    )


def _state_of(msg: dict[str, Any], fields: Sequence[str], path: Path) -> list[float]:
    out: list[float] = []
    for name in fields:
        value: Any = msg
        for part in name.split("."):
            if not isinstance(value, dict) or part not in value:
                raise BcoError(f"{path}: a message has no field {name!r} (fields: {sorted(msg)})")
            value = value[part]
        if isinstance(value, list):
            out.extend(float(v) for v in value)
        elif isinstance(value, int | float):
            out.append(float(value))
        else:
            raise BcoError(f"{path}: field {name!r} is not a number or a list of numbers")
    return out
