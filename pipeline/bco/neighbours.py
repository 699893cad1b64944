"""Nearest-neighbour distances between sets of points: the coverage measures of the exploration
(bco.analysis.coverage, and the candidates of `explore.strategy: auto`) are made of them."""

from __future__ import annotations

import numpy as np

CHUNK = 512
"""Queries compared at once (bounds the distance matrix held in memory)."""
EXPLORED_SAMPLE = 20_000
"""Explored transitions compared with (a fixed random subset beyond this)."""
DEMO_SAMPLE = 5_000
"""Demo transitions measured (a fixed random subset beyond this)."""
SPACING_SAMPLE = 2_000
"""Points whose nearest-neighbour distance gives a set's median spacing."""
RADIUS = 2.0
"""A demo transition is covered within this many times the explored set's median spacing."""


def nearest_distances(
    queries: np.ndarray, points: np.ndarray, skip: np.ndarray | None = None
) -> np.ndarray:
    """Each query's Euclidean distance to its nearest point (brute force in chunks: numpy has
    no spatial index, and these sizes take seconds); `skip[i]` is the index of a point query i
    must not be matched with (itself). Skipped by index, not by a zero distance: the expansion
    |q|^2 + |p|^2 - 2 q.p leaves a rounding error that grows with the features' norms, so a
    point's distance to itself comes out above zero in many dimensions."""
    squared = np.einsum("ij,ij->i", points, points)
    out = np.empty(len(queries))
    for start in range(0, len(queries), CHUNK):
        q = queries[start : start + CHUNK]
        d2 = np.einsum("ij,ij->i", q, q)[:, None] + squared[None, :] - 2.0 * q @ points.T
        d2 = np.maximum(d2, 0.0)
        if skip is not None:
            d2[np.arange(len(q)), skip[start : start + len(q)]] = np.inf
        out[start : start + len(q)] = np.sqrt(d2.min(axis=1))
    return out


def subset(x: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """`x`, or a random `n` of its rows in their order where it has more."""
    return x if len(x) <= n else x[np.sort(rng.choice(len(x), n, replace=False))]


def median_spacing(
    points: np.ndarray, rng: np.random.Generator, *, ignore_repeats: bool = False
) -> float:
    """The median distance of a sample of the points to its nearest other point. With
    `ignore_repeats`, of the positive distances only (an agent lying still repeats its
    transitions, which would drive the median to 0)."""
    probe = np.sort(rng.choice(len(points), min(SPACING_SAMPLE, len(points) - 1), replace=False))
    gaps = nearest_distances(points[probe], points, skip=probe)
    if not ignore_repeats:
        return max(float(np.median(gaps)), 1e-12)
    positive = gaps[gaps > 1e-9]
    return float(np.median(positive)) if len(positive) else 1.0
