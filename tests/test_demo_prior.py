"""A forward model's labels under an action prior fitted to the demos (`inverse_model.prior:
demos`). Known answers: where the demo transitions lie off the exploration, with errors many
times the model's fitted standard deviations, the fit gets back the demonstrator's action
frequencies, the errors' true scale and the labels a uniform prior gets wrong; a demonstrator
that uses every action alike keeps the model's own labels, whether the model's standard
deviations are too small or too large; heavy-tailed errors get heavy tails, where one Gaussian
scale would drift the prior to one action. The setting travels in the model file, the fit in the
audit file's metadata; anything but one forward model of discrete actions is refused."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from safetensors import safe_open

from bco import io
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.models import PRIOR_DEMOS, Architecture
from bco.stages.explore import ExploreSettings, explore
from bco.stages.infer import TAIL_DEGREES, _fit_student_t, fit_demo_prior, infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.types import Demos
from tests.test_forward_model import (
    FORWARD_LINEAR,
    TRAIN,
    _linear_transitions,
    pendulum_fit_refused,
)

DEMO_NOISE = 0.15
"""The demo transitions' error per feature, beyond the exploration's 0.01."""


def _forward_logits(change: np.ndarray, means: np.ndarray, model_std: float) -> np.ndarray:
    """A forward model's logits, -q/2, for one-feature changes about each action's mean."""
    return -0.5 * ((change[:, None] - means[None, :]) / model_std) ** 2


@pytest.mark.parametrize("model_std", [0.25, 2.0])
def test_a_demonstrator_using_every_action_alike_keeps_the_models_labels(model_std):
    """Whether the model's standard deviation is smaller or larger than its errors (0.5,
    Gaussian), the fit finds the errors' scale, all but Gaussian tails and the uniform prior,
    and labels as the model does; a prior fitted alone to blunt likelihoods would drift to the
    middle action."""
    rng = np.random.default_rng(1)
    means = np.array([-1.0, 0.0, 1.0])
    actions = rng.integers(0, 3, 20_000)
    change = means[actions] + 0.5 * rng.normal(size=len(actions))
    logits = _forward_logits(change, means, model_std)
    fitted = fit_demo_prior(logits, 1)
    np.testing.assert_allclose(fitted.prior, 1 / 3, atol=0.02)
    assert fitted.degrees_of_freedom >= 16
    assert fitted.error_scale == pytest.approx(0.5 / model_std, rel=0.05)
    assert np.mean(fitted.probs.argmax(axis=1) == logits.argmax(axis=1)) >= 0.99
    np.testing.assert_allclose(fitted.probs.sum(axis=1), 1.0)


def test_heavy_tailed_errors_keep_the_prior_where_one_gaussian_scale_drifts():
    """MountainCar's failure, in small: the actions' changes one model std apart, 95% of the
    errors a tenth of it and 5% ten times it. One Gaussian scale, set by the few, blunts the
    likelihoods of the many until the prior drifts to the middle action and the labels are
    nearly all wrong; the likeliest tails (heavy) keep the frequencies and the labels."""
    rng = np.random.default_rng(2)
    means, prior = np.array([-1.0, 0.0, 1.0]), np.array([0.36, 0.02, 0.62])
    actions = rng.choice(3, 5000, p=prior)
    far = rng.random(len(actions)) < 0.05
    errors = np.where(far, rng.normal(scale=10.0, size=far.shape), 0.1 * rng.normal(size=far.shape))
    logits = _forward_logits(means[actions] + errors, means, 1.0)
    fitted = fit_demo_prior(logits, 1)
    assert fitted.degrees_of_freedom <= 2
    np.testing.assert_allclose(fitted.prior, prior, atol=0.02)
    uniform_right = np.mean(logits.argmax(axis=1) == actions)
    assert np.mean(fitted.probs.argmax(axis=1) == actions) >= uniform_right - 0.01
    gaussian = _fit_student_t(-2 * logits, 1, TAIL_DEGREES[-1])
    assert gaussian.log_likelihood < fitted.log_likelihood
    assert np.mean(gaussian.probs.argmax(axis=1) == actions) < 0.5


@pytest.fixture(scope="module")
def off_exploration():
    """A linear forward model fitted to the exploration, and demo transitions whose changes
    carry DEMO_NOISE more error than the exploration's; the demonstrator never takes the
    middle action, the one a uniform prior picks where an error pushes a change toward it."""
    rng = np.random.default_rng(0)
    explored = _linear_transitions(rng.normal(size=(2000, 6)), rng.integers(0, 3, 2000))
    model, _ = fit_inverse_model(
        explored, tuple(range(6)), arch=FORWARD_LINEAR, config=TRAIN, seed=0
    )
    demo_rng = np.random.default_rng(100)
    actions = demo_rng.choice([0, 2], 1000)
    demo = _linear_transitions(demo_rng.normal(size=(1000, 6)), actions)
    demo.next_obs = demo.next_obs + demo_rng.normal(scale=DEMO_NOISE, size=demo.obs.shape)
    return model, demo, actions


def test_a_forward_model_gets_the_demos_frequencies_error_scale_and_labels(off_exploration):
    """The known answers: the demonstrator's frequencies; an error scale equal to the demo
    errors' standard deviation over the model's own, as a root mean square over the features;
    the labels of the two actions taken, nearly all right, where a uniform prior's are not.
    Over seeds 0-9 of data and network (AVX2 and default kernels alike) the uniform prior
    labelled at most 97.3% right, the fitted one at least 99.9%, with the least heavy tails
    tried (the errors are Gaussian) and a scale 0.973-0.993 of the known one."""
    model, demo, actions = off_exploration
    logits = model.forward(model.features(demo.obs, demo.next_obs))
    fitted = fit_demo_prior(logits, 6)
    frequencies = np.bincount(actions, minlength=3) / len(actions)
    np.testing.assert_allclose(fitted.prior, frequencies, atol=0.01)
    model_std = np.exp(model.log_std) * model.input_std[6:]
    error_std = np.hypot(DEMO_NOISE, 0.01)
    known_scale = np.sqrt(np.mean((error_std / model_std) ** 2))
    assert fitted.error_scale == pytest.approx(known_scale, rel=0.05)
    uniform_right = np.mean(logits.argmax(axis=1) == actions)
    fitted_right = np.mean(fitted.probs.argmax(axis=1) == actions)
    assert uniform_right <= 0.98 and fitted_right >= 0.995


def test_the_prior_travels_in_the_model_file_and_its_fit_in_the_audit(off_exploration, tmp_path):
    model, demo, actions = off_exploration
    fitted_model = replace(model, architecture=replace(model.architecture, prior=PRIOR_DEMOS))
    path = tmp_path / "idm.safetensors"
    io.write_model(path, fitted_model)
    with safe_open(str(path), framework="numpy") as f:
        assert json.loads(f.metadata()["bco"])["architecture"]["prior"] == "demos"
    back = io.read_model(path, role="inverse_model")
    assert back.architecture.prior == PRIOR_DEMOS
    assert "prior fitted to the demos" in back.architecture.describe()
    demos = _as_demos(demo)
    audit = infer_demo_actions(demos, back, model_sha256="x")
    out = tmp_path / "inferred.parquet"
    io.write_inferred(out, audit)
    record = io.read_inferred(out).meta["prior"]
    assert sum(record["actions"]) == pytest.approx(1.0, abs=1e-5) and record["error_scale"] > 1
    assert np.mean(audit.actions == actions) >= 0.995
    plain = infer_demo_actions(demos, model, model_sha256="x")  # the uniform prior, as before
    assert "prior" not in plain.meta
    io.write_model(tmp_path / "plain.safetensors", model)
    with safe_open(str(tmp_path / "plain.safetensors"), framework="numpy") as f:
        assert "prior" not in json.loads(f.metadata()["bco"])["architecture"]


def _as_demos(t) -> Demos:
    """Each transition as a two-frame demo episode."""
    n = len(t)
    return Demos(
        env=t.env,
        episode_index=np.repeat(np.arange(n), 2),
        frame_index=np.tile([0, 1], n),
        obs=np.stack([t.obs, t.next_obs], axis=1).reshape(2 * n, -1).astype(np.float32),
        terminated=np.zeros(2 * n, bool),
        truncated=np.tile([False, True], n),
    )


def test_anything_but_one_forward_model_of_discrete_actions_is_refused(cli, tmp_path):
    pendulum = explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=50))
    arch = Architecture((), prior=PRIOR_DEMOS)
    with pytest.raises(BcoError, match="Pendulum-v1's actions are continuous"):
        fit_inverse_model(pendulum, (0, 1, 2), arch=arch, config=TRAIN, seed=0)
    cartpole = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=50))
    for other, refusal in ((arch, "needs form forward"), (replace(FORWARD_LINEAR, ensemble=2,
                           prior=PRIOR_DEMOS), "ensemble 2 mixes several")):  # fmt: skip
        with pytest.raises(BcoError, match=refusal):
            fit_inverse_model(cartpole, (0, 1, 2, 3), arch=other, config=TRAIN, seed=0)
    pendulum_fit_refused(cli, tmp_path, ("--prior", "demos"), "continuous (use prior uniform)")
