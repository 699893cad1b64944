"""Per-transition uncertainty: the input-dependent std head, the audit's rank correlation of
uncertainty with the actual error, and cloning that weights or drops uncertain labels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bco import io
from bco.analysis.audit import audit_inferred_actions, score_inferred_actions, spearman
from bco.analysis.plots import audit_figure
from bco.envs import ActionSpace, EnvSpec, parse_indices
from bco.errors import BcoError
from bco.models import STD_INPUT, Architecture, TrainConfig
from bco.stages.clone import sample_weights
from bco.stages.demos import DemoSettings, record_demos
from bco.stages.explore import ExploreSettings, explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.training import train_max_likelihood

from .conftest import REPO

ARM = "0-3,6-7"  # Reacher's own features, as params.yaml declares them
TRAIN = TrainConfig(learning_rate=1e-3, batch_size=64, max_epochs=150, patience=20)


def test_spearman_matches_hand_computed_values_with_ties():
    assert spearman(np.array([1.0, 2, 3, 4]), np.array([1.0, 3, 2, 4])) == pytest.approx(0.8)
    # ties take their average rank: x ranks 1.5, 1.5, 3, 4
    x, y = np.array([1.0, 1, 2, 3]), np.array([0.0, 1, 1, 1])
    rx, ry = np.array([1.5, 1.5, 3, 4]), np.array([1, 3, 3, 3.0])
    assert spearman(x, y) == pytest.approx(np.corrcoef(rx, ry)[0, 1])
    assert spearman(np.ones(5), np.arange(5.0)) is None  # a constant has no ranking


def test_input_dependent_std_learns_where_the_noise_is():
    """Targets with noise std 0.05 for x < 0 and 0.5 for x > 0: the input head finds the two
    levels, the paper's fixed head one std for both."""
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, size=(4000, 1)).astype(np.float32)
    noise = np.where(x > 0, 0.5, 0.05) * rng.standard_normal((4000, 1))
    y = (2 * x + noise).astype(np.float32)
    space = ActionSpace(kind="continuous", low=(-5.0,), high=(5.0,))
    cfg = TrainConfig(learning_rate=1e-2, batch_size=128, max_epochs=200, patience=20)
    arch = Architecture((16,), "tanh", std_head=STD_INPUT)
    result = train_max_likelihood(x, y, action_space=space, arch=arch, config=cfg, seed=0)
    assert result.log_std is None and result.layers[-1][0].shape[0] == 2  # mean and log std
    h = np.tanh((np.array([[-0.5], [0.5]]) - result.input_mean) / result.input_std
                @ result.layers[0][0].T + result.layers[0][1])  # fmt: skip
    log_std = (h @ result.layers[1][0].T + result.layers[1][1])[:, 1]
    assert np.exp(log_std) == pytest.approx([0.05, 0.5], rel=0.25)
    fixed = train_max_likelihood(x, y, action_space=space, arch=Architecture((16,), "tanh"),
                                 config=cfg, seed=0)  # fmt: skip
    assert fixed.log_std is not None and 0.2 < float(np.exp(fixed.log_std[0])) < 0.45


@pytest.fixture(scope="module")
def reacher_audit():
    spec = EnvSpec("Reacher-v5")
    exploration = explore(spec, ExploreSettings(4000, seed=0))
    indices = parse_indices(ARM, 10)
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    demos, true = record_demos(expert, DemoSettings(episodes=10, max_transitions=50, seed=100))
    audits = {}
    for head in ("fixed", "input"):
        arch = Architecture((100, 100), "leaky_relu", std_head=head)
        model, _ = fit_inverse_model(exploration, indices, arch=arch, config=TRAIN, seed=0)
        audits[head] = (model, infer_demo_actions(demos, model, model_sha256=""))
    return audits, true


def test_reacher_uncertainty_varies_and_ranks_the_errors(reacher_audit):
    audits, true = reacher_audit
    _, fixed = audits["fixed"]
    _, varied = audits["input"]
    assert np.ptp(fixed.uncertainty()) == 0  # the paper's model: one std for every transition
    flat = score_inferred_actions(fixed, true)
    assert flat["uncertainty_error_spearman"] is None and flat["least_certain_error"] is None
    assert np.ptp(varied.uncertainty()) > 0
    assert len(np.unique(varied.std.round(6), axis=0)) > len(varied.std) // 2
    score = score_inferred_actions(varied, true)
    assert score["uncertainty_error_spearman"] >= 0.3
    assert score["least_certain_error"] > 1.5 * score["rest_error"]


def test_an_input_std_model_survives_its_file_and_refits(reacher_audit, tmp_path):
    audits, _ = reacher_audit
    model, inferred = audits["input"]
    io.write_model(tmp_path / "m.safetensors", model)
    back = io.read_model(tmp_path / "m.safetensors", role="inverse_model")
    assert back.architecture.std_head == STD_INPUT and back.log_std is None
    feats = model.features(inferred.obs, inferred.next_obs)
    np.testing.assert_array_equal(back.forward_with_std(feats)[1], model.forward_with_std(feats)[1])
    fixed_model, _ = audits["fixed"]
    assert b'"std_head"' not in io.model_bytes(fixed_model)  # older models keep their bytes
    t = explore(model.env.spec, ExploreSettings(300, seed=5))
    refit, _ = fit_inverse_model(t, model.input_indices, arch=model.architecture,
                                 config=dataclasses.replace(TRAIN, max_epochs=2), seed=1,
                                 init=model)  # fmt: skip
    assert refit.architecture.std_head == STD_INPUT


def test_audit_reports_error_by_uncertainty_and_draws_it(reacher_audit):
    audits, true = reacher_audit
    report = audit_inferred_actions(audits["input"][1], true)
    groups = report["error_by_uncertainty"]
    assert len(groups) == 10 and sum(g["transitions"] for g in groups) == report["transitions"]
    assert groups[-1]["mean_error"] > groups[0]["mean_error"]  # the least certain tenth errs more
    assert len(audit_figure(report).axes) == 3


def test_sample_weights_weight_or_drop_the_uncertain(reacher_audit):
    audits, _ = reacher_audit
    varied = audits["input"][1]
    assert sample_weights(varied, "none") is None
    np.testing.assert_array_equal(sample_weights(varied, "confidence"), varied.confidence)
    dropped = sample_weights(varied, "drop", 0.2)
    assert dropped.sum() == len(varied.confidence) - round(0.2 * len(varied.confidence))
    most_uncertain = varied.uncertainty().argmax()
    assert dropped[most_uncertain] == 0
    with pytest.raises(BcoError, match="--std-head input"):
        sample_weights(audits["fixed"][1], "drop", 0.1)


def test_weights_keep_wrong_labels_out_of_training():
    """Labels of class 0 on a quarter of class-1 inputs: weighted 0, they no longer pull the
    boundary, and held-out accuracy rises."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(2000, 2)).astype(np.float32)
    clean = (x[:, 0] > 0).astype(np.int64)
    labels, bad = clean.copy(), (clean == 1) & (rng.random(2000) < 0.5) & (x[:, 1] > 0)
    labels[bad] = 0
    space = ActionSpace(kind="discrete", n=2)
    cfg = TrainConfig(learning_rate=1e-2, batch_size=64, max_epochs=100, patience=10)
    weights = np.where(bad, 0.0, 1.0)
    test_x = rng.normal(size=(2000, 2)).astype(np.float32)
    test_y = (test_x[:, 0] > 0).astype(np.int64)

    def accuracy(w):
        r = train_max_likelihood(x, labels, action_space=space, arch=Architecture((8,)),
                                 config=cfg, seed=0, weights=w)  # fmt: skip
        h = np.maximum((test_x - r.input_mean) / r.input_std @ r.layers[0][0].T + r.layers[0][1],
                       0.01 * ((test_x - r.input_mean) / r.input_std @ r.layers[0][0].T
                               + r.layers[0][1]))  # fmt: skip
        out = h @ r.layers[1][0].T + r.layers[1][1]
        return float((out.argmax(axis=1) == test_y).mean())

    assert accuracy(weights) > accuracy(None) + 0.03
