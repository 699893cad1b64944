"""Per-transition uncertainty: the input-dependent std head, the audit's rank correlation of
uncertainty with the actual error, and cloning that weights or drops uncertain labels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bco import io
from bco.analysis.audit import audit_inferred_actions, score_inferred_actions, spearman
from bco.analysis.plots import audit_figure
from bco.envs import EnvSpec, parse_indices
from bco.errors import BcoError
from bco.models import STD_INPUT, Architecture, TrainConfig
from bco.settings import DemosSettings
from bco.stages.clone import sample_weights
from bco.stages.demos import record_demos
from bco.stages.explore import ExploreSettings, explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model

from . import claims
from .conftest import REPO

ARM = "0-3,6-7"  # Reacher's own features, as params.yaml declares them
TRAIN = TrainConfig(
    learning_rate=1e-3, batch_size=64, max_epochs=150, patience=20, val_fraction=0.3
)


def test_spearman_matches_hand_computed_values_with_ties():
    assert spearman(np.array([1.0, 2, 3, 4]), np.array([1.0, 3, 2, 4])) == pytest.approx(0.8)
    # ties take their average rank: x ranks 1.5, 1.5, 3, 4
    x, y = np.array([1.0, 1, 2, 3]), np.array([0.0, 1, 1, 1])
    rx, ry = np.array([1.5, 1.5, 3, 4]), np.array([1, 3, 3, 3.0])
    assert spearman(x, y) == pytest.approx(np.corrcoef(rx, ry)[0, 1])
    assert spearman(np.ones(5), np.arange(5.0)) is None  # a constant has no ranking


def test_input_dependent_std_learns_where_the_noise_is():
    """Targets with noise std 0.05 for x < 0 and 0.5 for x > 0 (a known answer): the input head
    finds the two levels, the paper's fixed head one std for both (their mixture, 0.355).
    scripts/test_margins.py, 10 seeds, AVX2 and default kernels: the levels came out at 0.88 to
    1.04 and 0.95 to 1.10 of the truth, the fixed std 0.345 to 0.366; the bounds below leave
    at least 5 standard deviations of that spread on each side."""
    result = claims.fit_head(*claims.heteroscedastic(0), STD_INPUT, 0)
    assert result.log_std is None and result.layers[-1][0].shape[0] == 2  # mean and log std
    low, high, fixed = claims.noise_levels(0)
    assert low == pytest.approx(claims.NOISE_LOW, rel=0.4)
    assert high == pytest.approx(claims.NOISE_HIGH, rel=0.4)
    assert 0.25 < fixed < 0.45


def test_uncertainty_ranks_the_errors_where_the_answer_is_known():
    """The audit's scores of an input-std model on the heteroscedastic problem, where a perfect
    std gives least-certain-tenth error / rest 2.0 and last tenth / first tenth 10: measured
    over 10 seeds, AVX2 and default kernels (scripts/test_margins.py), Spearman 0.648 to 0.662
    (s.d. 0.004), the ratios 1.97 to 2.02 (s.d. 0.02) and 9.5 to 10.3 (s.d. 0.3); each bound
    is more than 10 standard deviations below the worst run."""
    stats = claims.audit_statistics(0)
    assert stats["spearman"] > 0.5
    assert stats["least_over_rest"] > 1.5
    assert stats["last_tenth_over_first"] > 5
    inferred, true = claims.heteroscedastic_audit(0)
    assert len(audit_figure(audit_inferred_actions(inferred, true)).axes) == 3


@pytest.fixture(scope="module")
def reacher_audit():
    spec = EnvSpec("Reacher-v5")
    exploration = explore(spec, ExploreSettings(strategy="fixed", steps=4000, seed=0))
    indices = parse_indices(ARM, 10)
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    demos, true = record_demos(expert, DemosSettings(episodes=10, max_transitions=50, seed=100))
    audits = {}
    for head in ("fixed", "input"):
        arch = Architecture((100, 100), "leaky_relu", std_head=head)
        model, _ = fit_inverse_model(exploration, indices, arch=arch, config=TRAIN, seed=0)
        audits[head] = (model, infer_demo_actions(demos, model, model_sha256=""))
    return audits, true


def test_reacher_uncertainty_varies_per_transition(reacher_audit):
    """On Reacher the input head gives each transition its own std and the audit scores it;
    how well it ranks the errors is a result with a wide spread over seeds (20 sweep seeds at
    10 demos: median Spearman 0.32, from -0.26), reported by the sweep, not asserted here."""
    audits, true = reacher_audit
    _, fixed = audits["fixed"]
    _, varied = audits["input"]
    assert np.ptp(fixed.uncertainty()) == 0  # the paper's model: one std for every transition
    flat = score_inferred_actions(fixed, true)
    assert flat["uncertainty_error_spearman"] is None and flat["least_certain_error"] is None
    assert np.ptp(varied.uncertainty()) > 0
    assert len(np.unique(varied.std.round(6), axis=0)) > len(varied.std) // 2
    score = score_inferred_actions(varied, true)
    assert -1 <= score["uncertainty_error_spearman"] <= 1
    assert score["least_certain_error"] >= 0 and score["rest_error"] >= 0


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
    t = explore(model.env.spec, ExploreSettings(strategy="fixed", steps=300, seed=5))
    refit, _ = fit_inverse_model(t, model.input_indices, arch=model.architecture,
                                 config=dataclasses.replace(TRAIN, max_epochs=2), seed=1,
                                 init=model)  # fmt: skip
    assert refit.architecture.std_head == STD_INPUT


def test_audit_reports_error_by_uncertainty_and_draws_it(reacher_audit):
    """The audit's tenths by uncertainty on Reacher; that the least certain tenth errs more is
    asserted where the answer is known (test_uncertainty_ranks_the_errors_where_...)."""
    audits, true = reacher_audit
    report = audit_inferred_actions(audits["input"][1], true)
    groups = report["error_by_uncertainty"]
    assert len(groups) == 10 and sum(g["transitions"] for g in groups) == report["transitions"]
    uncertainty = [g["mean_uncertainty"] for g in groups]
    assert uncertainty == sorted(uncertainty)  # tenths from the most to the least certain
    assert len(audit_figure(report).axes) == 3


def test_sample_weights_weight_or_drop_the_uncertain(reacher_audit):
    audits, _ = reacher_audit
    varied = audits["input"][1]
    assert sample_weights(varied, "none", 0.1) is None
    np.testing.assert_array_equal(sample_weights(varied, "confidence", 0.1), varied.confidence)
    dropped = sample_weights(varied, "drop", 0.2)
    assert dropped.sum() == len(varied.confidence) - round(0.2 * len(varied.confidence))
    most_uncertain = varied.uncertainty().argmax()
    assert dropped[most_uncertain] == 0
    with pytest.raises(BcoError, match="--std-head input"):
        sample_weights(audits["fixed"][1], "drop", 0.1)


def test_weights_keep_wrong_labels_out_of_training():
    """Class-0 labels on every class-1 input with x1 > 0.5: unweighted, the classifier learns
    the wrong region (held-out accuracy 0.846 is the known answer); weighted 0, those labels
    no longer pull the boundary. 10 seeds, AVX2 and default kernels (scripts/test_margins.py):
    gain 0.135 to 0.172 (s.d. 0.011), weighted accuracy 0.985 to 1.0 (s.d. 0.004); the bounds
    are 5 and 8 s.d. below the worst run."""
    result = claims.weighting_gain(0)
    assert result["gain"] > 0.08, result
    assert result["weighted"] > 0.95, result
