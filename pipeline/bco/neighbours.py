"""Nearest-neighbour distances between sets of points: the coverage measures of the exploration
(bco.analysis.coverage, and the candidates of `explore.strategy: auto`) are made of them."""

from __future__ import annotations

import numpy as np

CHUNK = 512
"""Queries compared at once (bounds the distance matrix held in memory)."""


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
