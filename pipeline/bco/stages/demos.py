"""Stages `demos` and `import-demos`: state-only demonstrations, recorded from an expert or
brought from a dataset recorded elsewhere.

The states go to the demo file; the demonstrator's actions, where known, go to a separate,
withheld file that only audits and the BC baseline read. No BCO stage opens it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from bco.envs import EnvInfo, parse_indices
from bco.errors import BcoError
from bco.models import Model
from bco.rollout import run_episodes
from bco.settings import DemosSettings
from bco.types import DemoActions, Demos, ProgressFn, RecordedEpisode


def record_demos(
    expert: Model,
    settings: DemosSettings,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[Demos, DemoActions]:
    """Roll out the expert, acting by its mode or by samples (`actions`); keep at most
    `max_transitions` per episode."""
    episodes, seed, max_transitions = settings.episodes, settings.seed, settings.max_transitions
    info = expert.env
    deterministic = settings.actions == "mode"
    eps = run_episodes(
        info,
        expert,
        episodes,
        seed,
        deterministic=deterministic,
        workers=workers,
        progress=progress,
    )
    returns = [ep.total_return for ep in eps]  # of the whole episode, before any cut
    ep_idx, frames, states, term, trunc = [], [], [], [], []
    a_ep, a_frame, acts = [], [], []
    for i, ep in enumerate(eps):
        t = ep.length if max_transitions is None else min(ep.length, max_transitions)
        cut = t < ep.length
        ep_idx.append(np.full(t + 1, i, np.int64))
        frames.append(np.arange(t + 1, dtype=np.int64))
        states.append(ep.obs[: t + 1])
        last_term = np.zeros(t + 1, bool)
        last_trunc = np.zeros(t + 1, bool)
        last_term[-1] = ep.terminated and not cut
        last_trunc[-1] = ep.truncated or cut
        term.append(last_term)
        trunc.append(last_trunc)
        a_ep.append(np.full(t, i, np.int64))
        a_frame.append(np.arange(t, dtype=np.int64))
        acts.append(ep.actions[:t])
    meta = {
        "seed": seed,
        "episodes": episodes,
        "max_transitions": max_transitions,
        "expert_episode_returns": returns,
        "expert_mean_return": float(np.mean(returns)),
    }
    if not deterministic:  # the paper's demonstrations keep the file they always had
        meta["expert_actions"] = settings.actions
    demos = Demos(
        env=info,
        episode_index=np.concatenate(ep_idx),
        frame_index=np.concatenate(frames),
        obs=np.concatenate(states),
        terminated=np.concatenate(term),
        truncated=np.concatenate(trunc),
        meta=meta,
    )
    actions = DemoActions(
        env=info,
        episode_index=np.concatenate(a_ep),
        frame_index=np.concatenate(a_frame),
        actions=np.concatenate(acts),
        meta={"seed": seed, "episodes": episodes, "max_transitions": max_transitions},
    )
    return demos, actions


def demos_from_recording(
    env: EnvInfo,
    episodes: Sequence[RecordedEpisode],
    *,
    obs_indices: str = "all",
    source: str = "demos",
    meta: dict[str, Any] | None = None,
) -> tuple[Demos, DemoActions | None]:
    """Demos (and the withheld actions, where the recording has them) from trajectories
    recorded elsewhere. `obs_indices` picks and orders the recording's state features to form
    the environment's observation (another layout or gym version); every check names `source`.
    """
    if not episodes:
        raise BcoError(f"{source}: holds no episode")
    width = _state_width(episodes, source)
    indices = list(parse_indices(obs_indices, width))
    if len(indices) != env.obs_dim:
        mapped = (
            "" if obs_indices == "all" else f", --obs-indices {obs_indices} picks {len(indices)}"
        )
        raise BcoError(
            f"{source}: the recorded states have {width} features{mapped}; {env.env_id} "
            f"observes {env.obs_dim} (pick them with --obs-indices, such as 0-{env.obs_dim - 1})"
        )
    with_actions = [e.actions is not None for e in episodes]
    if any(with_actions) and not all(with_actions):
        raise BcoError(f"{source}: some episodes have actions and others not")
    if not any(len(e.obs) > 1 for e in episodes):
        raise BcoError(
            f"{source}: every one of the {len(episodes)} episodes has a single state, so there "
            "is no transition to imitate"
        )
    ep_idx, frames, states, term, trunc, acts = [], [], [], [], [], []
    for i, e in enumerate(episodes):
        n = len(e.obs)
        ep_idx.append(np.full(n, i, np.int64))
        frames.append(np.arange(n, dtype=np.int64))
        states.append(np.asarray(e.obs, dtype=np.float32)[:, indices])
        last = np.arange(n) == n - 1
        term.append(last & e.terminated)
        trunc.append(last & (not e.terminated))
        if e.actions is not None:
            acts.append(_actions(e.actions, n - 1, env, f"{source}: episode {i}"))
    obs = np.concatenate(states)
    bad = ~np.isfinite(obs).all(axis=1)
    if bad.any():
        raise BcoError(
            f"{source}: {int(bad.sum())} states hold NaN or infinite values (first in episode "
            f"{int(np.concatenate(ep_idx)[bad][0])}); fix or drop those episodes"
        )
    returns = _returns(episodes)
    info: dict[str, Any] = {**(meta or {}), "episodes": len(episodes), "obs_indices": obs_indices}
    if returns is not None:
        info["demonstrator_episode_returns"] = returns
        info["demonstrator_mean_return"] = float(np.mean(returns))
    demos = Demos(
        env=env,
        episode_index=np.concatenate(ep_idx),
        frame_index=np.concatenate(frames),
        obs=obs,
        terminated=np.concatenate(term),
        truncated=np.concatenate(trunc),
        meta=info,
    )
    if not acts:
        return demos, None
    lengths = [len(e.obs) - 1 for e in episodes]
    actions = DemoActions(
        env=env,
        episode_index=np.concatenate([np.full(t, i, np.int64) for i, t in enumerate(lengths)]),
        frame_index=np.concatenate([np.arange(t, dtype=np.int64) for t in lengths]),
        actions=np.concatenate(acts),
        meta={k: v for k, v in info.items() if not k.startswith("demonstrator_")},
    )
    return demos, actions


def _state_width(episodes: Sequence[RecordedEpisode], source: str) -> int:
    widths = set()
    for i, e in enumerate(episodes):
        if e.obs.ndim != 2:
            raise BcoError(
                f"{source}: episode {i}'s states have shape {e.obs.shape}; expected one flat "
                "vector per state"
            )
        widths.add(e.obs.shape[1])
    if len(widths) > 1:
        raise BcoError(f"{source}: the episodes' states have different widths {sorted(widths)}")
    return widths.pop()


def _actions(actions: np.ndarray, transitions: int, env: EnvInfo, where: str) -> np.ndarray:
    """One episode's actions in the environment's action space, or a one-line refusal."""
    a = np.asarray(actions)
    if len(a) != transitions:
        raise BcoError(
            f"{where} has {len(a)} actions for {transitions + 1} states; expected one action "
            "per transition"
        )
    space = env.action_space
    if not np.issubdtype(a.dtype, np.number):
        raise BcoError(f"{where}: actions of type {a.dtype}, expected numbers")
    if not np.isfinite(a.astype(np.float64)).all():
        raise BcoError(f"{where}: actions hold NaN or infinite values")
    if space.is_discrete:
        flat = a.reshape(len(a), -1)
        if flat.shape[1] != 1 or (flat != np.round(flat)).any():
            raise BcoError(
                f"{where}: actions of shape {a.shape}; {env.env_id} takes one whole number "
                f"0..{space.n - 1} per step"
            )
        ints = flat[:, 0].astype(np.int64)
        if len(ints) and (ints.min() < 0 or ints.max() >= space.n):
            raise BcoError(f"{where}: actions outside 0..{space.n - 1} for {env.env_id}")
        return ints
    flat = a.reshape(len(a), -1).astype(np.float32)
    if flat.shape[1] != space.dim:
        raise BcoError(
            f"{where}: actions have {flat.shape[1]} dimensions, {env.env_id} takes {space.dim}"
        )
    return flat


def _returns(episodes: Sequence[RecordedEpisode]) -> list[float] | None:
    """Each episode's return: the dataset's own where given, else the sum of its rewards."""
    out = []
    for e in episodes:
        if e.episode_return is not None:
            out.append(float(e.episode_return))
        elif e.rewards is not None:
            out.append(float(np.asarray(e.rewards, dtype=np.float64).sum()))
        else:
            return None
    return out
