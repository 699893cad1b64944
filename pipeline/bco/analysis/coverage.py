"""How well the exploration covers the demonstrator's transitions, in the inverse model's own
input space (agent features of (s, s' - s), normalised as the model normalises them). A demo
transition far from every explored one is where the inverse model extrapolates, and where its
inferred actions go wrong: the coverage says so before any cloning.

The radius is relative to the exploration's own spacing: the median distance of an explored
transition to its nearest other one."""

from __future__ import annotations

import numpy as np

from bco.models import Model
from bco.neighbours import (
    DEMO_SAMPLE,
    EXPLORED_SAMPLE,
    RADIUS,
    median_spacing,
    nearest_distances,
    subset,
)
from bco.types import Transitions


def exploration_coverage(
    model: Model, exploration: Transitions, obs: np.ndarray, next_obs: np.ndarray, *, seed: int = 0
) -> dict[str, float]:
    """The share of demo transitions whose nearest explored transition lies within RADIUS times
    the exploration's median nearest-neighbour spacing (`coverage`), and the median demo
    transition's distance to its nearest explored one in units of that spacing
    (`demo_distance`: about 1 where the demos lie inside the explored cloud). `obs`, `next_obs`
    are the demo transitions (an audit file's)."""
    rng = np.random.default_rng(seed)
    demo = subset(_inputs(model, obs, next_obs), DEMO_SAMPLE, rng)
    explored = subset(_inputs(model, exploration.obs, exploration.next_obs), EXPLORED_SAMPLE, rng)
    spacing = median_spacing(explored, rng)
    distance = nearest_distances(demo, explored) / spacing
    return {
        "coverage": float(np.mean(distance <= RADIUS)),
        "demo_distance": float(np.median(distance)),
    }


def _inputs(model: Model, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
    features = model.features(obs, next_obs).astype(np.float64)
    return (features - model.input_mean) / model.input_std
