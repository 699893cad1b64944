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
