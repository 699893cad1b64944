"""Exploration coverage of the demo transitions, in the inverse model's input space."""

from __future__ import annotations

import numpy as np

from bco import io
from bco.analysis.coverage import RADIUS, exploration_coverage
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


def _model(cartpole_run):
    exploration = io.read_transitions(cartpole_run.exploration)
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    return exploration, idm


def test_explored_transitions_are_covered_and_far_ones_are_not(cartpole_run):
    """Known answers: the exploration's own transitions lie at distance 0 from it; the same
    transitions moved far outside it (every agent feature shifted by 100 of the model's input
    standard deviations) lie beyond any radius."""
    exploration, idm = _model(cartpole_run)
    own = exploration_coverage(idm, exploration, exploration.obs, exploration.next_obs)
    assert own == {"coverage": 1.0, "demo_distance": 0.0}
    shift = 100 * idm.input_std[:4].astype(np.float32)
    far = exploration_coverage(
        idm, exploration, exploration.obs + shift, exploration.next_obs + shift
    )
    assert far["coverage"] == 0.0 and far["demo_distance"] > 10 * RADIUS


def test_coverage_does_not_depend_on_where_the_features_lie(cartpole_run, tmp_path):
    """Known answer: moving the exploration and the demos together, by 1000 of the model's input
    standard deviations in every feature, moves no distance between them. (The rounding error of
    a distance grows with the features' norms: a point's distance to itself must not be taken
    for the exploration's spacing.)"""
    exploration, idm = _model(cartpole_run)
    demos = io.read_demos(cartpole_run.demos)
    rows, next_rows = demos.transition_rows()
    obs, next_obs = demos.obs[rows], demos.obs[next_rows]
    here = exploration_coverage(idm, exploration, obs, next_obs)
    shift = (1000 * idm.input_std[:4]).astype(np.float32)
    moved = exploration.__class__(**{**exploration.__dict__, "obs": exploration.obs + shift,
                                     "next_obs": exploration.next_obs + shift})  # fmt: skip
    there = exploration_coverage(idm, moved, obs + shift, next_obs + shift)
    assert 0.5 < here["coverage"] <= 1.0
    assert abs(there["coverage"] - here["coverage"]) <= 0.01
    assert abs(there["demo_distance"] - here["demo_distance"]) <= 0.05 * here["demo_distance"]


def test_score_inference_reports_the_coverage(cli, cartpole_run, tmp_path):
    _, idm = _model(cartpole_run)
    io.write_model(tmp_path / "idm.safetensors", idm)
    inferred = tmp_path / "inferred.parquet"
    r = cli(
        "infer-demo-actions",
        "--demos",
        str(cartpole_run.demos),
        "--model",
        str(tmp_path / "idm.safetensors"),
        "--out",
        str(inferred),
    )
    assert r.code == 0, r.err
    r = cli(
        "score-inference",
        "--inferred",
        str(inferred),
        "--true-actions",
        str(cartpole_run.withheld),
        "--exploration",
        str(cartpole_run.exploration),
        "--model",
        str(tmp_path / "idm.safetensors"),
        "--out",
        str(tmp_path / "s.json"),
    )
    assert r.code == 0, r.err
    metrics = io.read_json(tmp_path / "s.json", "metrics")
    assert (
        0.0 <= metrics["exploration_coverage"] <= 1.0 and metrics["exploration_demo_distance"] > 0
    )
