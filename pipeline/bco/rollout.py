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
from typing import Any

import gymnasium as gym
import numpy as np

from bco import seeds
from bco.envs import EnvInfo, EnvSpec, colored_actions, random_actions
from bco.models import Model
from bco.threads import limit_worker_threads
from bco.types import Episode, ProgressFn, RandomExploration, Transitions

SHARD_STEPS = 2000
EPISODES_PER_TASK = 10


_ENV_CACHE: dict[str, list[gym.Env]] = {}

PAPER_EXPLORATION = RandomExploration()

# Random actions are drawn from each episode's generator in blocks: one call per block instead of
# one per step. The block size is part of what makes a seed reproduce its actions, so it is fixed.
RANDOM_BLOCK = 64


def _envs_for(spec: EnvSpec, n: int) -> list[gym.Env]:
    """n environments of one spec, kept for the life of the (worker) process."""
    key = repr((spec.env_id, sorted(spec.kwargs.items())))
    envs = _ENV_CACHE.setdefault(key, [])
    while len(envs) < n:
        envs.append(spec.make())
    return envs[:n]


class _RandomActions:
    """Uniform random actions of one episode, from that episode's own generator; continuous
    ones scaled about the range's middle by the episode's amplitude, drawn first from
    U(min_amplitude, 1) where min_amplitude is below 1 (at 1 nothing is drawn: the paper's
    actions, byte for byte)."""

    def __init__(
        self, info: EnvInfo, rng: np.random.Generator, exploration: RandomExploration
    ) -> None:
        self.space = info.action_space
        self.rng = rng
        self.repeat = exploration.action_repeat
        self.exponent = exploration.noise_exponent
        low = exploration.min_amplitude
        self.amplitude = 1.0 if low >= 1 else float(rng.uniform(low, 1.0))
        # Colored noise is drawn for a whole episode at once, so its slow components span it.
        self.length = info.max_episode_steps or RANDOM_BLOCK
        self.block: np.ndarray | list = []
        self.pos = 0
        self.held = 0

    def next(self):
        if self.held == 0:
            if self.pos == len(self.block):
                if self.exponent > 0:
                    block = colored_actions(self.space, self.rng, self.length, self.exponent)
                else:
                    block = random_actions(self.space, self.rng, RANDOM_BLOCK)
                if self.amplitude != 1.0:
                    block = self._scaled(block)
                self.block = block.tolist() if self.space.is_discrete else block
                self.pos = 0
            self.pos += 1
            self.held = self.repeat
        self.held -= 1
        return self.block[self.pos - 1]

    def _scaled(self, block: np.ndarray) -> np.ndarray:
        low = np.asarray(self.space.low, dtype=np.float32)
        high = np.asarray(self.space.high, dtype=np.float32)
        middle = (low + high) / 2
        return (middle + np.float32(self.amplitude) * (block - middle)).astype(np.float32)


def _play(
    info: EnvInfo,
    model: Model | None,
    deterministic: bool,
    episode_seeds: list[int],
    max_steps: int | None,
    exploration: RandomExploration = PAPER_EXPLORATION,
) -> list[Episode]:
    """One episode per seed, from reset(seed), cut after max_steps if given (then truncated);
    without a model, random actions as `exploration` draws them.

    The episodes run in lock-step on one environment each, so a policy's forward pass is one
    batched numpy call per step for all of them rather than one call per episode and step.
    """
    envs = _envs_for(info.spec, len(episode_seeds))
    rngs = [seeds.episode_rng(seed) for seed in episode_seeds]
    randoms = [_RandomActions(info, rng, exploration) for rng in rngs]
    discrete = info.action_space.is_discrete
    states: list[list[np.ndarray]] = []
    for env, seed in zip(envs, episode_seeds, strict=True):
        obs, _ = env.reset(seed=seed)
        states.append([np.asarray(obs, dtype=np.float32)])
    actions: list[list] = [[] for _ in episode_seeds]
    rewards: list[list[float]] = [[] for _ in episode_seeds]
    ended: list[tuple[bool, bool]] = [(False, False)] * len(episode_seeds)
    active = list(range(len(episode_seeds)))
    while active:
        if model is None:
            chosen = [randoms[i].next() for i in active]
        else:
            out = model.forward(model.features(np.stack([states[i][-1] for i in active])))
            if deterministic:
                chosen = list(model.greedy(out))
            else:
                chosen = [model.draw(out[j], rngs[i]) for j, i in enumerate(active)]
        still = []
        for i, a in zip(active, chosen, strict=True):
            obs, r, terminated, truncated, _ = envs[i].step(int(a) if discrete else a)
            states[i].append(np.asarray(obs, dtype=np.float32))
            actions[i].append(a)
            rewards[i].append(r)
            if max_steps is not None and len(rewards[i]) >= max_steps and not terminated:
                truncated = True
            if terminated or truncated:
                ended[i] = (bool(terminated), bool(truncated))
            else:
                still.append(i)
        active = still
    episodes = []
    for i, seed in enumerate(episode_seeds):
        if discrete:
            act_arr = np.asarray(actions[i], dtype=np.int64)
        else:
            act_arr = np.asarray(actions[i], dtype=np.float32).reshape(len(actions[i]), -1)
        episodes.append(
            Episode(
                seed, np.stack(states[i]), act_arr, np.asarray(rewards[i], np.float64), *ended[i]
            )
        )
    return episodes


# --------------------------------------------------------------------------- tasks


def _random_steps_task(args: tuple[EnvInfo, int, int, RandomExploration]) -> list[Episode]:
    info, shard_seed, steps, exploration = args
    out: list[Episode] = []
    remaining = steps
    k = 0
    while remaining > 0:
        # Sequential: each episode may use only the steps that the previous ones left.
        episode_seed = seeds.shard_episode_seed(shard_seed, k)
        [ep] = _play(info, None, False, [episode_seed], remaining, exploration)
        out.append(ep)
        remaining -= ep.length
        k += 1
    return out


def _episodes_task(
    args: tuple[EnvInfo, Model | None, bool, list[int], int | None],
) -> list[Episode]:
    info, model, deterministic, episode_seeds, max_steps = args
    return _play(info, model, deterministic, episode_seeds, max_steps)


def _map(
    fn: Callable[[Any], list[Episode]],
    tasks: list[Any],
    workers: int,
    progress: ProgressFn | None,
    units: Iterable[int],
) -> list[list[Episode]]:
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
    with ctx.Pool(min(workers, len(tasks)), initializer=limit_worker_threads) as pool:
        for res, u in zip(pool.imap(fn, tasks), units, strict=True):
            results.append(res)
            if progress:
                progress(u)
    return results


def resolve_workers(workers: int) -> int:
    """0 means one worker per core."""
    return workers if workers > 0 else max(1, os.cpu_count() or 1)


def random_steps(
    info: EnvInfo,
    steps: int,
    seed: int,
    *,
    label: str,
    exploration: RandomExploration = PAPER_EXPLORATION,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> Transitions:
    """Exactly `steps` interactions of a random policy with uniform marginals, drawn as
    `exploration` says (independent or colored, held, scaled per episode), as transitions."""
    part = RandomPart(exploration, steps, seed, label)
    [t] = random_parts(info, [part], workers=workers, progress=progress)
    return t


@dataclass(frozen=True)
class RandomPart:
    """One exploration of `random_parts`: `steps` interactions drawn as `exploration` says."""

    exploration: RandomExploration
    steps: int
    seed: int
    label: str


def random_parts(
    info: EnvInfo,
    parts: list[RandomPart],
    *,
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> list[Transitions]:
    """Each part's transitions, as `random_steps` would give it alone, with the shards of every
    part shared out over one pool of workers."""
    tasks, units, owners = [], [], []
    for i, part in enumerate(parts):
        sizes = [SHARD_STEPS] * (part.steps // SHARD_STEPS)
        if part.steps % SHARD_STEPS:
            sizes.append(part.steps % SHARD_STEPS)
        for s, n in zip(seeds.shard_seeds(part.seed, len(sizes)), sizes, strict=True):
            tasks.append((info, s, n, part.exploration))
            units.append(n)
            owners.append(i)
    shards = _map(_random_steps_task, tasks, resolve_workers(workers), progress, units)
    episodes: list[list[Episode]] = [[] for _ in parts]
    for owner, shard in zip(owners, shards, strict=True):
        episodes[owner].extend(shard)
    return [
        episodes_to_transitions(info, eps, part.label)
        for eps, part in zip(episodes, parts, strict=True)
    ]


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
    episode_seeds = [seed + i for i in range(episodes)]
    chunks = [
        episode_seeds[i : i + EPISODES_PER_TASK] for i in range(0, episodes, EPISODES_PER_TASK)
    ]
    tasks = [(info, model, deterministic, c, max_steps) for c in chunks]
    results = _map(_episodes_task, tasks, resolve_workers(workers), progress, map(len, chunks))
    return [ep for chunk in results for ep in chunk]


class ContinuingRollout:
    """Interaction that carries on across calls, as BCO(alpha)'s loop needs.

    Each call runs the given policy for n more steps from wherever the previous call stopped,
    resetting only when an episode ends, so small per-iteration budgets still reach the later
    parts of episodes. Episode k starts from reset(seed + k).
    """

    def __init__(self, info: EnvInfo, seed: int) -> None:
        self.info = info
        self.seed = seed
        self.env = info.spec.make()
        self.rng = seeds.episode_rng(seed)
        self.episode = -1
        self._start_episode()

    def _start_episode(self) -> None:
        self.episode += 1
        obs, _ = self.env.reset(seed=self.seed + self.episode)
        self.obs = np.asarray(obs, dtype=np.float32)
        self.frame = 0

    def run(self, model: Model, steps: int, label: str, deterministic: bool = False) -> Transitions:
        """The next `steps` interactions of `model` (sampled actions unless deterministic)."""
        discrete = self.info.action_space.is_discrete
        cols: dict[str, list] = {
            k: [] for k in ("ep", "frame", "obs", "act", "next", "rew", "term", "trunc")
        }
        for _ in range(steps):
            out = model.forward(model.features(self.obs[None, :]))
            a = (model.greedy(out) if deterministic else model.draw(out, self.rng))[0]
            obs, r, terminated, truncated, _ = self.env.step(int(a) if discrete else a)
            next_obs = np.asarray(obs, dtype=np.float32)
            for key, value in zip(
                cols,
                (self.episode, self.frame, self.obs, a, next_obs, r, terminated, truncated),
                strict=True,
            ):
                cols[key].append(value)
            self.frame += 1
            if terminated or truncated:
                self._start_episode()
            else:
                self.obs = next_obs
        actions = np.asarray(cols["act"], dtype=np.int64 if discrete else np.float32)
        return Transitions(
            env=self.info,
            episode_index=np.asarray(cols["ep"], np.int64),
            frame_index=np.asarray(cols["frame"], np.int64),
            obs=np.stack(cols["obs"]),
            actions=actions if discrete else actions.reshape(steps, -1),
            next_obs=np.stack(cols["next"]),
            rewards=np.asarray(cols["rew"], np.float32),
            terminated=np.asarray(cols["term"], bool),
            truncated=np.asarray(cols["trunc"], bool),
            policy=[label] * steps,
        )


def episodes_to_transitions(info: EnvInfo, episodes: list[Episode], label: str) -> Transitions:
    """Episodes as transition rows, numbered 0, 1, ... in order, all labelled `label`."""
    n = sum(ep.length for ep in episodes)
    ep_index = np.concatenate([np.full(ep.length, i, np.int64) for i, ep in enumerate(episodes)])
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
