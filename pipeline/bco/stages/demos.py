"""Stage `demos`: state-only demonstrations recorded from an expert.

The states go to the demo file; the expert's actions go to a separate, withheld file that only
audits and the BC baseline read. No BCO stage opens it.
"""

from __future__ import annotations

import numpy as np

from bco.models import Model
from bco.rollout import run_episodes
from bco.settings import DemosSettings
from bco.types import DemoActions, Demos, ProgressFn


def record_demos(
    expert: Model,
    settings: DemosSettings,
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> tuple[Demos, DemoActions]:
    """Roll out the expert deterministically; keep at most `max_transitions` per episode."""
    episodes, seed, max_transitions = settings.episodes, settings.seed, settings.max_transitions
    info = expert.env
    eps = run_episodes(info, expert, episodes, seed, workers=workers, progress=progress)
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
