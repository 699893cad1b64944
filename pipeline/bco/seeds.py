"""Named seed streams: every offset that turns a user's seed into a specific random stream.

All randomness in bco is derived from explicit seeds, so the same seed and params give the same
artifact bytes. The offsets keep streams apart (the evaluation episodes of an iteration never
reuse the agent's own episodes, a refit never reuses another iteration's shuffling); they are part
of what makes a seed reproduce its results, so changing one changes every artifact it touches.
"""

from __future__ import annotations

import numpy as np

ROLLOUT_SALT = 0xB0C
"""Mixed into every episode's action generator, apart from the environment's reset seed."""

SHARD_STRIDE = 100_003
"""Episode k of an exploration shard resets with shard_seed * SHARD_STRIDE + k (a prime)."""

EVALUATION_SEED = 1_000_000
"""First reset seed of the `evaluate` stage's episodes (and BCO(alpha)'s final evaluation)."""

BCO_ALPHA_EVALUATION_SEED = 2_000_000
"""First reset seed of the episodes that judge BCO(alpha)'s iterations."""

IMPROVE_ITERATION_STRIDE = 10_000
"""Each BCO(alpha) iteration is judged on its own episodes, this far apart."""

IMPROVE_ROLLOUT_SEED = 3_000_000
"""First reset seed of BCO(alpha)'s post-demonstration interaction."""

RUN_SEED_STRIDE = 2**31
"""A BCO(alpha) run's seed moves every reset seed of its post-demonstration and judging episodes
this far, past the offsets of any run judged fewer than 200,000 times, so runs of different seeds
share no episode; with seeds below 2**31 (bco.settings) the reset seeds still fit an int64."""

ADVERSARIAL_EVALUATION_SEED = 2_000_000
"""First reset seed of the adversarial baselines' learning-curve episodes."""

ADVERSARIAL_SEED_STRIDE = 1_000
"""Learning-curve episodes of different training seeds start this far apart."""

EXPERT_EVALUATION_OFFSET = 10_000
"""Expert returns are measured on reset seeds from training seed + this."""

RANDOM_EVALUATION_OFFSET = 20_000
"""Random-policy returns are measured on reset seeds from training seed + this."""


def episode_rng(seed: int) -> np.random.Generator:
    """The action generator of the episode (or continuing rollout) reset with `seed`."""
    return np.random.default_rng([seed, ROLLOUT_SALT])


def shard_seeds(seed: int, shards: int) -> list[int]:
    """One seed per exploration shard; they depend only on the shard's position."""
    states = np.random.SeedSequence(seed).generate_state(shards, dtype=np.uint32)
    return [int(s) for s in states]


def shard_episode_seed(shard_seed: int, k: int) -> int:
    """The reset seed of the k-th episode of a shard."""
    return shard_seed * SHARD_STRIDE + k


AUTO_EXPLORATION_SALT = 0xA070
"""Mixed into the seeds of `explore.strategy: auto`'s parts, apart from the fixed strategy's."""


def auto_exploration_seed(seed: int, phase: int, k: int) -> int:
    """The seed of part k of phase `phase` (0: the candidates' probes, 1: the rest) of an
    auto exploration with seed `seed`."""
    state = np.random.SeedSequence([seed, AUTO_EXPLORATION_SALT, phase, k]).generate_state(1)
    return int(state[0])


def bco_alpha_evaluation_seed(seed: int, iteration: int) -> int:
    """First reset seed of the episodes judging iteration `iteration` of the BCO(alpha) run
    with training seed `seed` (seed 0: the offsets above alone)."""
    return BCO_ALPHA_EVALUATION_SEED + IMPROVE_ITERATION_STRIDE * iteration + RUN_SEED_STRIDE * seed


def bco_alpha_rollout_seed(seed: int) -> int:
    """Reset seed of the first post-demonstration episode of the BCO(alpha) run with `seed`."""
    return IMPROVE_ROLLOUT_SEED + RUN_SEED_STRIDE * seed


ENSEMBLE_MEMBER_STRIDE = 1_000_003
"""Member k of an inverse-model ensemble trains with seed + k times this (a prime): member 0 is
the single model, and no member shares a seed with another run's sweep seeds."""


def ensemble_member_seed(seed: int, member: int) -> int:
    """Training seed (split, shuffling, init) of an ensemble's member `member`."""
    return seed + ENSEMBLE_MEMBER_STRIDE * member


def refit_seed(seed: int, iteration: int) -> int:
    """Training seed (split, shuffling, init) of BCO(alpha)'s refits in `iteration`."""
    return seed + iteration


def adversarial_evaluation_seed(seed: int) -> int:
    """First reset seed of the learning-curve episodes of an adversarial run with `seed`."""
    return ADVERSARIAL_EVALUATION_SEED + ADVERSARIAL_SEED_STRIDE * seed
