"""Running a policy (random, cloned or expert) in an environment, on every core.

Work is cut into fixed shards (a number of steps, or a run of episodes) whose seeds depend only
on the shard's position, so the result is the same whatever the number of worker processes.
Each worker runs whole episodes with a numpy forward pass per step. gymnasium's vector envs step
all sub-environments in lock-step and were slower than this for small per-step costs here.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from bco.artifacts import Transitions
from bco.envs import EnvInfo, EnvSpec, random_actions
from bco.models import Model

ProgressFn = Callable[[int], None]  # called with the number of units just completed

SHARD_STEPS = 2000
EPISODES_PER_TASK = 10


@dataclass
class Episode:
    seed: int
    obs: np.ndarray  # (T + 1, obs_dim): every visited state, the final one included
    actions: np.ndarray  # (T,) or (T, act_dim)
    rewards: np.ndarray  # (T,)
    terminated: bool
    truncated: bool

    @property
    def length(self) -> int:
        return len(self.rewards)

    @property
    def total_return(self) -> float:
        return float(self.rewards.sum(dtype=np.float64))


class _Actor:
    """Chooses actions: uniformly at random, or from a model (deterministic or sampled)."""

    def __init__(self, info: EnvInfo, model: Model | None, deterministic: bool) -> None:
        self.info = info
        self.model = model
        self.deterministic = deterministic

    def __call__(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.model is None:
            return random_actions(self.info.action_space, rng, 1)[0]
        features = self.model.features(obs[None, :])
        if self.deterministic:
            return self.model.act(features)[0]
        return self.model.sample(features, rng)[0]


_ENV_CACHE: dict[str, object] = {}


def _env_for(spec: EnvSpec):
    key = repr((spec.env_id, sorted(spec.kwargs.items())))
    if key not in _ENV_CACHE:
        _ENV_CACHE[key] = spec.make()
    return _ENV_CACHE[key]


def _step_action(a: np.ndarray, info: EnvInfo):
    return int(a) if info.action_space.is_discrete else np.asarray(a, dtype=np.float32)


def _play(
    info: EnvInfo,
    actor: _Actor,
    seed: int,
    max_steps: int | None,
) -> Episode:
    """One episode from reset(seed), cut after max_steps if given (then flagged truncated)."""
    env = _env_for(info.spec)
    rng = np.random.default_rng([seed, 0xB0C])
    obs, _ = env.reset(seed=seed)
    states = [np.asarray(obs, dtype=np.float32)]
    actions, rewards = [], []
    terminated = truncated = False
    while not (terminated or truncated):
        a = actor(states[-1], rng)
        obs, r, terminated, truncated, _ = env.step(_step_action(a, info))
        states.append(np.asarray(obs, dtype=np.float32))
        actions.append(a)
        rewards.append(r)
        if max_steps is not None and len(rewards) >= max_steps and not terminated:
            truncated = True
    act_arr = np.asarray(actions)
    if info.action_space.is_discrete:
        act_arr = act_arr.astype(np.int64)
    else:
        act_arr = act_arr.astype(np.float32).reshape(len(actions), -1)
    return Episode(
        seed, np.stack(states), act_arr, np.asarray(rewards, np.float64), terminated, truncated
    )


# --------------------------------------------------------------------------- tasks


def _steps_task(args: tuple[EnvInfo, Model | None, bool, int, int]) -> list[Episode]:
    info, model, deterministic, shard_seed, steps = args
    actor = _Actor(info, model, deterministic)
    out: list[Episode] = []
    remaining = steps
    k = 0
    while remaining > 0:
        ep = _play(info, actor, shard_seed * 100_003 + k, max_steps=remaining)
        out.append(ep)
        remaining -= ep.length
        k += 1
    return out


def _episodes_task(
    args: tuple[EnvInfo, Model | None, bool, list[int], int | None],
) -> list[Episode]:
    info, model, deterministic, seeds, max_steps = args
    actor = _Actor(info, model, deterministic)
    return [_play(info, actor, s, max_steps) for s in seeds]


def _map(fn, tasks: list, workers: int, progress: ProgressFn | None, units: Iterable[int]):
    """Run tasks in order-preserving fashion on `workers` processes, reporting progress."""
    units = list(units)
    results = []
    if workers <= 1 or len(tasks) <= 1:
        for task, u in zip(tasks, units, strict=True):
            results.append(fn(task))
            if progress:
                progress(u)
        return results
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    with ctx.Pool(min(workers, len(tasks))) as pool:
        for res, u in zip(pool.imap(fn, tasks), units, strict=True):
            results.append(res)
            if progress:
                progress(u)
    return results


def resolve_workers(workers: int) -> int:
    """0 means one worker per core."""
    return workers if workers > 0 else max(1, os.cpu_count() or 1)


def collect_steps(
    info: EnvInfo,
    model: Model | None,
    steps: int,
    seed: int,
    *,
    label: str,
    deterministic: bool = False,
    workers: int = 1,
    progress: ProgressFn | None = None,
    first_episode: int = 0,
) -> Transitions:
    """Exactly `steps` interactions of a policy (None: uniform random), as transitions."""
    shard_sizes = [SHARD_STEPS] * (steps // SHARD_STEPS)
    if steps % SHARD_STEPS:
        shard_sizes.append(steps % SHARD_STEPS)
    seeds = np.random.SeedSequence(seed).generate_state(len(shard_sizes), dtype=np.uint32)
    tasks = [
        (info, model, deterministic, int(s), n) for s, n in zip(seeds, shard_sizes, strict=True)
    ]
    shards = _map(_steps_task, tasks, resolve_workers(workers), progress, shard_sizes)
    episodes = [ep for shard in shards for ep in shard]
    return episodes_to_transitions(info, episodes, label, first_episode)


def run_episodes(
    info: EnvInfo,
    model: Model | None,
    episodes: int,
    seed: int,
    *,
    deterministic: bool = True,
    workers: int = 1,
    max_steps: int | None = None,
    progress: ProgressFn | None = None,
) -> list[Episode]:
    """`episodes` whole episodes, episode i started from reset(seed + i)."""
    seeds = [seed + i for i in range(episodes)]
    chunks = [seeds[i : i + EPISODES_PER_TASK] for i in range(0, episodes, EPISODES_PER_TASK)]
    tasks = [(info, model, deterministic, c, max_steps) for c in chunks]
    results = _map(_episodes_task, tasks, resolve_workers(workers), progress, map(len, chunks))
    return [ep for chunk in results for ep in chunk]


def episodes_to_transitions(
    info: EnvInfo, episodes: list[Episode], label: str, first_episode: int = 0
) -> Transitions:
    n = sum(ep.length for ep in episodes)
    ep_index = np.concatenate(
        [np.full(ep.length, first_episode + i, np.int64) for i, ep in enumerate(episodes)]
    )
    frame_index = np.concatenate([np.arange(ep.length, dtype=np.int64) for ep in episodes])
    terminated = np.zeros(n, bool)
    truncated = np.zeros(n, bool)
    ends = np.cumsum([ep.length for ep in episodes]) - 1
    terminated[ends] = [ep.terminated for ep in episodes]
    truncated[ends] = [ep.truncated for ep in episodes]
    return Transitions(
        env=info,
        episode_index=ep_index,
        frame_index=frame_index,
        obs=np.concatenate([ep.obs[:-1] for ep in episodes]),
        actions=np.concatenate([ep.actions for ep in episodes]),
        next_obs=np.concatenate([ep.obs[1:] for ep in episodes]),
        rewards=np.concatenate([ep.rewards for ep in episodes]).astype(np.float32),
        terminated=terminated,
        truncated=truncated,
        policy=[label] * n,
    )
