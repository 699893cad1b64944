"""Stage `explore`: the pre-demonstration interactions I_pre of a random policy.

With `strategy: fixed` the random policy is the one the settings describe (the paper's by
default). With `strategy: auto` the exploration chooses itself. First come probes,
`probe_share` x `steps` more interactions spread over candidate random policies (colored
noise, held actions, per-episode amplitudes). Each candidate is scored by how near its
transitions come to the demonstrated ones in the inverse model's input space: the mean
distance of a demo transition to its nearest explored one. A candidate whose actions are
correlated in time must come nearer than the independent ones by CORRELATED_MARGIN to rank above
them. Then the `steps` go to the best candidate, or to the best two mixed where the mixture
comes nearer. The probes count in I_pre and stay in the data. Only the demo states are read:
the demonstrator's actions stay withheld, and no episode starts anywhere but at the
environment's own reset.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from bco import seeds
from bco.envs import EnvInfo, EnvSpec
from bco.errors import BcoError
from bco.models import transition_features
from bco.neighbours import (
    DEMO_SAMPLE,
    EXPLORED_SAMPLE,
    RADIUS,
    median_spacing,
    nearest_distances,
    subset,
)
from bco.rollout import RandomPart, random_parts, random_steps
from bco.settings import EXPLORE_AUTO, ExploreSettings
from bco.types import Demos, ProgressFn, RandomExploration, Transitions

RANDOM_POLICY = "random"

CANDIDATES: tuple[RandomExploration, ...] = (
    RandomExploration(),
    RandomExploration(noise_exponent=1.0),
    RandomExploration(noise_exponent=2.0),
    RandomExploration(action_repeat=4),
    RandomExploration(action_repeat=10),
)
"""The candidates of `strategy: auto`, the paper's first: independent, pink and red noise, and
actions held 4 and 10 steps. For continuous actions each comes twice more: also with
per-episode amplitudes (min_amplitude 0)."""

CORRELATED_MARGIN = 0.1
"""A candidate whose actions are correlated in time (held, colored) ranks by its demo distance
divided by 1 - CORRELATED_MARGIN. Such actions are predictable from the state, whose velocities
carry the last actions, so an inverse model fitted to them may read the state where it should
read the action's effect; the independent draws are the randomized experiment. Where the
candidates come about equally near the demos (Ant), policies cloned from the independent
draws' labels score higher, though those labels are not closer on average; where held or
colored actions reach demo states that independent draws do not (MountainCar, Acrobot), they
come nearer by far more than the margin."""


@dataclass(frozen=True)
class CandidateScore:
    """How one candidate exploration's probe covers the demo transitions."""

    label: str
    exploration: RandomExploration
    steps: int
    demo_distance: float
    """Mean distance of a demo transition to its nearest explored one, in units of the probes'
    median spacing: the score (lower covers better)."""
    coverage: float
    """Share of demo transitions within RADIUS spacings of an explored one."""

    @property
    def rank_distance(self) -> float:
        """The demo distance the candidates are ranked by (CORRELATED_MARGIN)."""
        return _ranked(self.demo_distance, self.exploration.correlated_in_time)

    def record(self) -> dict[str, Any]:
        return {
            "label": self.label,
            **self.exploration.changed(),
            "steps": self.steps,
            "demo_distance": self.demo_distance,
            "coverage": self.coverage,
            "correlated_in_time": self.exploration.correlated_in_time,
            "rank_distance": self.rank_distance,
        }


def explore(
    spec: EnvSpec,
    settings: ExploreSettings,
    *,
    demos: Demos | None = None,
    agent_features: str = "all",
    workers: int = 1,
    progress: ProgressFn | None = None,
) -> Transitions:
    """`steps` transitions (s, a, s', r) of random actions, reproducible from `seed`: as the
    settings describe (`strategy: fixed`), or chosen by how they cover the transitions of
    `demos` in the `agent_features` the inverse model sees (`strategy: auto`, after
    `planned_steps` - `steps` interactions of probes)."""
    info = spec.describe()
    idx = list(info.feature_indices(agent_features))  # refused before any work, either strategy
    if settings.min_amplitude < 1 and info.action_space.is_discrete:
        raise BcoError(
            f"explore.min_amplitude {settings.min_amplitude:g} scales continuous actions; "
            f"{spec.env_id}'s are discrete (leave it at 1)"
        )
    if settings.strategy == EXPLORE_AUTO:
        if demos is None:
            raise BcoError(
                "explore.strategy auto chooses the exploration by the demo states: pass "
                "--demos (or use --strategy fixed)"
            )
        return _auto(info, settings, demos, idx, workers, progress)
    exploration = RandomExploration.of(settings)
    t = random_steps(
        info,
        settings.steps,
        settings.seed,
        label=RANDOM_POLICY,
        exploration=exploration,
        workers=workers,
        progress=progress,
    )
    # The paper's exploration (independent draws, no repeat) keeps the file it always had.
    meta = {"seed": settings.seed, "steps": settings.steps, "policy": RANDOM_POLICY}
    t.meta = {**meta, **exploration.changed()}
    return t


def candidates(info: EnvInfo) -> list[RandomExploration]:
    """`strategy: auto`'s candidates for an environment's action space."""
    if info.action_space.is_discrete:
        return list(CANDIDATES)
    return [*CANDIDATES, *(replace(c, min_amplitude=0.0) for c in CANDIDATES)]


def probe_steps(info: EnvInfo, settings: ExploreSettings) -> int:
    """Each candidate's probe under `strategy: auto`: its share of `probe_share` x `steps`, at
    most `probe_episodes` whole episodes where the environment has a step limit (a long budget
    needs no longer probes to rank its candidates)."""
    pool = len(candidates(info))
    per_candidate = int(settings.steps * settings.probe_share) // pool
    if info.max_episode_steps is not None:
        per_candidate = min(per_candidate, settings.probe_episodes * info.max_episode_steps)
    if per_candidate < 1:
        raise BcoError(
            f"explore.steps {settings.steps}: too few for {pool} candidate explorations "
            f"at probe_share {settings.probe_share:g} (raise --steps or --probe-share)"
        )
    return per_candidate


def planned_steps(info: EnvInfo, settings: ExploreSettings) -> int:
    """The interactions `explore` will take: `steps`, and with strategy auto its probes."""
    if settings.strategy != EXPLORE_AUTO:
        return settings.steps
    return settings.steps + probe_steps(info, settings) * len(candidates(info))


def candidate_label(exploration: RandomExploration) -> str:
    """A candidate's name in the policy column and the metadata: 'random' for the paper's."""
    changed = exploration.changed()
    return " ".join([RANDOM_POLICY, *(f"{k}={v:g}" for k, v in changed.items())])


def _auto(
    info: EnvInfo,
    settings: ExploreSettings,
    demos: Demos,
    idx: list[int],
    workers: int,
    progress: ProgressFn | None,
) -> Transitions:
    first, second = demos.transition_rows()
    if demos.env.obs_dim != info.obs_dim:
        raise BcoError(
            f"demos of {demos.env.obs_dim}-dim states cannot score explorations of "
            f"{info.env_id}, whose states have {info.obs_dim}"
        )
    if not len(first):
        raise BcoError("the demos hold no transitions to score the candidates by (one frame each)")
    pool = candidates(info)
    per_candidate = probe_steps(info, settings)
    rest = settings.steps
    probes = random_parts(
        info,
        [
            RandomPart(c, per_candidate, seeds.auto_exploration_seed(settings.seed, 0, k), "")
            for k, c in enumerate(pool)
        ],
        workers=workers,
        progress=progress,
    )
    scores, mixture = score_candidates(
        pool, probes, demos.obs[first], demos.obs[second], idx, seed=settings.seed
    )
    best = best_candidate(scores)
    chosen = [best, mixture[1]] if mixture is not None else [best]
    shares = [rest - rest // len(chosen) * (len(chosen) - 1)] + [rest // len(chosen)] * (
        len(chosen) - 1
    )
    parts = [
        RandomPart(pool[k], n, seeds.auto_exploration_seed(settings.seed, 1, j), "")
        for j, (k, n) in enumerate(zip(chosen, shares, strict=True))
        if n > 0
    ]
    main = random_parts(info, parts, workers=workers, progress=progress) if parts else []
    labelled = [_labelled(t, candidate_label(c)) for t, c in zip(probes, pool, strict=True)]
    labelled += [
        _labelled(t, candidate_label(p.exploration)) for t, p in zip(main, parts, strict=True)
    ]
    out = labelled[0]
    for t in labelled[1:]:
        out = out.extend(t)
    out.meta = {
        "seed": settings.seed,
        "steps": settings.steps,
        "policy": RANDOM_POLICY,
        "strategy": EXPLORE_AUTO,
        "probe_share": settings.probe_share,
        "agent_features": idx,
        "demo_transitions": len(first),
        "candidates": [s.record() for s in scores],
        "chosen": [scores[k].label for k in chosen],
        "mixture_demo_distance": mixture[0] if mixture is not None else None,
    }
    return out


def score_candidates(
    pool: list[RandomExploration],
    probes: list[Transitions],
    demo_obs: np.ndarray,
    demo_next_obs: np.ndarray,
    idx: list[int],
    *,
    seed: int = 0,
) -> tuple[list[CandidateScore], tuple[float, int] | None]:
    """Each candidate's coverage of the demo transitions, and (demo distance, index of the
    second candidate) where half the best candidate's probe with half the runner-up's lies
    closer to the demo transitions than the best one's alone (None otherwise). Candidates, and
    the mixture, rank by `CandidateScore.rank_distance`: a mixture with a candidate correlated
    in time takes its margin.

    Every candidate is measured on one scale: features (s, s' - s) of the agent-specific
    indices, normalised by the mean and standard deviation of all the probes together, and
    distances in units of the probes' median nearest-neighbour spacing (of their positive
    distances: an agent lying still repeats its transitions). The score is the mean distance,
    not a share within a radius, so that a candidate that explores nowhere near the demos still
    ranks by how near it comes. Equal probe sizes keep the comparison fair; the mixture is
    measured at that same size."""
    rng = np.random.default_rng(seed)
    explored = [transition_features(t.obs, t.next_obs, idx).astype(np.float64) for t in probes]
    stacked = np.concatenate(explored)
    mean, std = stacked.mean(axis=0), stacked.std(axis=0)
    std = np.where(std > 1e-8, std, 1.0)
    demo = (transition_features(demo_obs, demo_next_obs, idx) - mean) / std
    demo = subset(demo, DEMO_SAMPLE, rng)
    points = [subset((x - mean) / std, EXPLORED_SAMPLE, rng) for x in explored]
    spacing = median_spacing(np.concatenate(points), rng, ignore_repeats=True)
    distances = np.stack([nearest_distances(demo, p) for p in points]) / spacing
    scores = [
        CandidateScore(
            label=candidate_label(c),
            exploration=c,
            steps=len(t),
            demo_distance=float(np.mean(d)),
            coverage=float(np.mean(d <= RADIUS)),
        )
        for c, t, d in zip(pool, probes, distances, strict=True)
    ]
    order = sorted(range(len(pool)), key=lambda k: (scores[k].rank_distance, k))
    best, runner_up = order[0], order[1]
    halves = [_half(points[k], rng) for k in (best, runner_up)]
    mixed = np.minimum(nearest_distances(demo, halves[0]), nearest_distances(demo, halves[1]))
    mixed_distance = float(np.mean(mixed / spacing))
    correlated = any(pool[k].correlated_in_time for k in (best, runner_up))
    if _ranked(mixed_distance, correlated) < scores[best].rank_distance:
        return scores, (mixed_distance, runner_up)
    return scores, None


def best_candidate(scores: list[CandidateScore]) -> int:
    """The index of the best-ranked candidate (`CandidateScore.rank_distance`; the first of
    equals)."""
    return min(range(len(scores)), key=lambda k: (scores[k].rank_distance, k))


def _ranked(demo_distance: float, correlated_in_time: bool) -> float:
    return demo_distance / (1.0 - CORRELATED_MARGIN) if correlated_in_time else demo_distance


def _half(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return points[np.sort(rng.permutation(len(points))[: max(1, len(points) // 2)])]


def _labelled(t: Transitions, label: str) -> Transitions:
    t.policy = [label] * len(t)
    return t
