"""The domain types every part of bco passes around: data sets, rollouts, references, callbacks.

Plain dataclasses over numpy arrays with the behaviour that belongs to the data (appending
transitions, choosing demo episodes, matching true actions to frames). No file I/O: reading and
writing them is `bco.io`'s job, so the algorithms never depend on a file format.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bco.envs import EnvInfo
from bco.errors import BcoError

ProgressFn = Callable[[int], None]
"""Called with the number of work units (steps, episodes, epochs) just completed."""
EpochFn = Callable[[int, float], None]
"""Called after each training epoch with (epoch, validation loss)."""
LogFn = Callable[[str], None]
"""Receives one human-readable progress line."""

REFERENCE_EXPERT = "expert"
REFERENCE_DEMONSTRATOR = "demonstrator"

Meta = dict[str, Any]
"""Free-form provenance recorded in an artifact's metadata (seeds, params, hashes)."""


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
    meta: Meta = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.obs)

    @property
    def n_episodes(self) -> int:
        return len(set(self.episode_index.tolist()))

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


@dataclass(frozen=True)
class RandomExploration:
    """How the random policy of `explore` draws its actions (bco.rollout.random_steps); the
    defaults are the paper's: a new uniform draw every step over the full action range."""

    action_repeat: int = 1
    """Each action held for this many steps."""
    noise_exponent: float = 0.0
    """Colored noise of power spectrum 1/f^beta with uniform marginals (0: independent draws)."""
    min_amplitude: float = 1.0
    """Continuous actions: each episode's scaled about the range's middle by a draw from
    U(min_amplitude, 1) (1: none drawn)."""

    @classmethod
    def of(cls, settings: Any) -> RandomExploration:
        """The exploration an `explore` section (bco.settings.ExploreSettings) asks for."""
        return cls(settings.action_repeat, settings.noise_exponent, settings.min_amplitude)

    @property
    def correlated_in_time(self) -> bool:
        """Whether an action depends on the ones before it (held, or colored noise): then the
        state, whose velocities carry the last actions, predicts the next one in the data."""
        return self.action_repeat > 1 or self.noise_exponent > 0

    def changed(self) -> dict[str, float]:
        """The fields not at the paper's value, in declared order (the file's metadata)."""
        paper = RandomExploration()
        names = ("action_repeat", "noise_exponent", "min_amplitude")
        return {n: getattr(self, n) for n in names if getattr(self, n) != getattr(paper, n)}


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
    meta: Meta = field(default_factory=dict)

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
    meta: Meta = field(default_factory=dict)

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


@dataclass
class RecordedEpisode:
    """One demonstrated trajectory as a dataset from elsewhere holds it: every visited state, and
    the actions and rewards where the dataset has them (actions go to the withheld file)."""

    obs: np.ndarray  # (T + 1, width of the dataset's state)
    actions: np.ndarray | None  # (T,) or (T, act_dim); None for an action-free dataset
    rewards: np.ndarray | None  # (T,); None where the dataset has none
    terminated: bool  # ended in a terminal state (not cut by a time limit or the recording)
    episode_return: float | None = None  # the dataset's own return of the whole episode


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
    meta: Meta = field(default_factory=dict)

    def uncertainty(self) -> np.ndarray:
        """Per transition, how unsure the inverse model was: 1 - the softmax probability of the
        inferred action (discrete), or the model's standard deviation as a share of the action
        range, averaged over dimensions (continuous; input-independent for the paper's model)."""
        if self.probs is not None or self.std is None:
            return 1.0 - self.confidence.astype(np.float64)
        space = self.env.action_space
        span = np.asarray(space.high, np.float64) - np.asarray(space.low, np.float64)
        return (self.std.astype(np.float64) / span).mean(axis=1)


@dataclass
class Episode:
    """One rollout: every visited state, the actions taken and the rewards received."""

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


@dataclass
class EpisodeReturns:
    """Per-episode returns of an evaluation, and the rollouts themselves (not written)."""

    env: EnvInfo
    seeds: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    meta: Meta = field(default_factory=dict)
    episodes: list[Episode] = field(default_factory=list)


@dataclass(frozen=True)
class ExpertReference:
    """The returns that normalise scores: expert = 1, random = 0; or, where the domain has no
    bco expert, the demonstrator's mean return = 1 (the share of the demonstrator)."""

    expert_return: float
    random_return: float
    env_id: str | None = None  # the environment they were measured on, where known
    kind: str = "expert"  # REFERENCE_EXPERT or REFERENCE_DEMONSTRATOR

    def labels(self, score: float | None) -> dict[str, Any]:
        """What a metrics file adds to say which reference its normalized `score` uses
        (nothing for the paper's expert, so those files keep their bytes)."""
        if self.kind == REFERENCE_EXPERT:
            return {}
        return {
            "reference": self.kind,
            "demonstrator_return": self.expert_return,
            "share_of_demonstrator": score,
        }

    @property
    def measured_expert(self) -> float | None:
        """The expert's return, where this reference is an expert's."""
        return self.expert_return if self.kind == REFERENCE_EXPERT else None

    def normalize(self, value: float) -> float:
        span = self.expert_return - self.random_return
        if abs(span) < 1e-9:
            raise BcoError("expert and random returns are equal: the score cannot be normalised")
        return (value - self.random_return) / span


@dataclass(frozen=True)
class Evaluation:
    """The summary of one evaluation: mean return, its standard error, the normalised score."""

    env_id: str
    episodes: int
    seed: int
    deterministic: bool
    mean_return: float
    stderr_return: float
    mean_length: float
    expert_return: float | None = None
    random_return: float | None = None
    normalized_score: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The metrics file's content (every field, None where there is no reference)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class IterationRecord:
    """One BCO(alpha) iteration (iteration 0 is BCO(0) on the same demos)."""

    iteration: int
    post_demo_interactions: int
    idm_samples: int
    mean_return: float
    stderr_return: float
    normalized_score: float
    idm_val_loss: float
    changed_share: float
    evaluation_interactions: int

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class DomainMetrics:
    """Every metrics file of one domain's folder, as read, for the report."""

    domain: str
    files: dict[str, dict[str, Any]]  # file name under metrics/ -> content
    bco_alpha: list[dict[str, Any]]  # metrics/bco_alpha/*.json, one per run
    sweep_runs: list[dict[str, Any]]  # data/sweeps/<domain>.json "runs"
