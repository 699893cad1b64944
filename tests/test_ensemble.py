"""Ensembles: members trained alike from their own seeds, stored in one file; inverse models
label by their mean softmax or the mixture of their Gaussians, policies act by their mean."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bco import io
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.models import (
    INPUT_STATE,
    INPUT_TRANSITION,
    ROLE_INVERSE_MODEL,
    ROLE_POLICY,
    Architecture,
    Model,
)
from bco.settings import EvaluateSettings
from bco.stages.clone import behavioral_clone
from bco.stages.evaluate import evaluate
from bco.stages.infer import _ensemble_labels
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


@pytest.fixture(scope="module")
def exploration(cartpole_run):
    return io.read_transitions(cartpole_run.exploration)


def test_an_ensemble_of_one_is_the_single_model_and_members_differ(exploration, tmp_path):
    single, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=3)
    three, metrics = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=replace(LINEAR, ensemble=3), config=FAST_TRAIN, seed=3
    )
    members = three.members()
    assert len(members) == 3 and metrics["ensemble"] == 3 and len(metrics["members_val_loss"]) == 3
    # Member 0 trains from the single model's seed: the same weights.
    for (w0, b0), (w, b) in zip(members[0].layers, single.layers, strict=True):
        assert np.array_equal(w0, w) and np.array_equal(b0, b)
    assert not np.array_equal(members[0].layers[0][0], members[1].layers[0][0])
    io.write_model(tmp_path / "e.safetensors", three)
    back = io.read_model(tmp_path / "e.safetensors")
    assert back.architecture.ensemble == 3
    assert io.model_bytes(back) == io.model_bytes(three)


def test_every_member_trains_on_the_normalisation_it_acts_with(exploration):
    """The file holds one input normalisation (member 0's), so member k trains with it: its
    weights are those of a single fit at its seed given that normalisation, and members whose
    normalisations differ cannot make one ensemble."""
    from bco.models import transition_features
    from bco.seeds import ensemble_member_seed
    from bco.training import fit_model

    three, _ = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=replace(LINEAR, ensemble=3), config=FAST_TRAIN, seed=3
    )
    first = three.members()[0]
    x = transition_features(exploration.obs, exploration.next_obs, [0, 1, 2, 3])

    def fit_alone(k: int, normalization: tuple[np.ndarray, np.ndarray] | None = None) -> Model:
        alone, _ = fit_model(
            x,
            exploration.actions,
            role=ROLE_INVERSE_MODEL,
            env=exploration.env,
            input_kind=INPUT_TRANSITION,
            input_indices=(0, 1, 2, 3),
            arch=LINEAR,
            config=FAST_TRAIN,
            seed=ensemble_member_seed(3, k),
            normalization=normalization,
        )
        return alone

    for k, member in enumerate(three.members()[1:], start=1):
        alone = fit_alone(k, normalization=(first.input_mean, first.input_std))
        for (w, b), (wa, ba) in zip(member.layers, alone.layers, strict=True):
            assert np.array_equal(w, wa) and np.array_equal(b, ba)
        own = fit_alone(k)
        assert not np.array_equal(own.input_mean, first.input_mean)  # its own split's
        with pytest.raises(ValueError, match="share one input normalisation"):
            Model.ensemble_of([first, own])


def test_a_refit_continues_every_member_and_keeps_the_ensemble(exploration):
    arch = replace(LINEAR, ensemble=2)
    first, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=arch, config=FAST_TRAIN, seed=0)
    again, _ = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=arch, config=FAST_TRAIN, seed=1, init=first
    )
    assert again.architecture.ensemble == 2 and len(again.others) == 1
    with pytest.raises(BcoError, match="cannot continue an ensemble of 2 as one of 1"):
        fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=1,
                          init=first)  # fmt: skip


def _constant_gaussian(env, mean: float, std: float) -> Model:
    """A linear continuous inverse model whose every output is N(mean, std^2)."""
    dim = env.action_space.dim
    return Model(
        role=ROLE_INVERSE_MODEL, env=env, architecture=Architecture(()),
        input_kind=INPUT_TRANSITION, input_indices=(0,), input_mean=np.zeros(2, np.float32),
        input_std=np.ones(2, np.float32),
        layers=[(np.zeros((dim, 2), np.float32), np.full(dim, mean, np.float32))],
        log_std=np.full(dim, math.log(std), np.float32),
    )  # fmt: skip


def test_the_mixture_std_adds_the_members_disagreement():
    """Known answer: two members N(-0.2, 0.1^2) and N(0.2, 0.1^2) make the mixture N(0, s^2)
    with s^2 = 0.1^2 + 0.2^2; two that agree keep their own std."""
    env = EnvSpec("Pendulum-v1").describe()
    features = np.zeros((5, 2), np.float32)
    apart = Model.ensemble_of(
        [_constant_gaussian(env, -0.2, 0.1), _constant_gaussian(env, 0.2, 0.1)]
    )
    _, actions, std, _ = _ensemble_labels(apart, features)
    np.testing.assert_allclose(actions, 0.0, atol=1e-6)
    np.testing.assert_allclose(std, math.hypot(0.1, 0.2), rtol=1e-5)
    alike = Model.ensemble_of(
        [_constant_gaussian(env, 0.3, 0.1), _constant_gaussian(env, 0.3, 0.1)]
    )
    _, actions, std, confidence = _ensemble_labels(alike, features)
    np.testing.assert_allclose(actions, 0.3, rtol=1e-6)
    np.testing.assert_allclose(std, 0.1, rtol=1e-5)
    _, _, _, apart_confidence = _ensemble_labels(apart, features)
    assert (apart_confidence < confidence).all()


def test_a_file_whose_members_do_not_match_its_header_is_refused(exploration, tmp_path):
    two, _ = fit_inverse_model(
        exploration, (0, 1, 2, 3), arch=replace(LINEAR, ensemble=2), config=FAST_TRAIN, seed=0
    )
    three = replace(two, architecture=replace(two.architecture, ensemble=3))
    io.write_model(tmp_path / "three.safetensors", three)
    with pytest.raises(BcoError, match=r"missing the tensor 'members\.2\.layers\.0\.weight'"):
        io.read_model(tmp_path / "three.safetensors")
    one = replace(two, architecture=replace(two.architecture, ensemble=1))
    io.write_model(tmp_path / "one.safetensors", one)
    with pytest.raises(BcoError, match="header names an ensemble of 1, the file holds 2 members"):
        io.read_model(tmp_path / "one.safetensors")


def _constant_policy(env, out: list[float]) -> Model:
    """A linear policy whose every output (logits or means) is `out`."""
    dim, n = len(out), env.obs_dim
    return Model(
        role=ROLE_POLICY, env=env, architecture=Architecture(()), input_kind=INPUT_STATE,
        input_indices=tuple(range(n)), input_mean=np.zeros(n, np.float32),
        input_std=np.ones(n, np.float32),
        layers=[(np.zeros((dim, n), np.float32), np.asarray(out, np.float32))],
        log_std=None if env.action_space.is_discrete else np.zeros(dim, np.float32),
    )  # fmt: skip


def test_a_policy_ensemble_acts_by_its_members_mean():
    """Known answers. Continuous: members whose means are -0.2 and 0.4 act 0.1. Discrete:
    members with action probabilities (0.999, 0.001), (0.1, 0.9), (0.1, 0.9) act 1, the argmax
    of their mean probabilities (0.4, 0.6), where the mean of their logits would pick 0."""
    pendulum = EnvSpec("Pendulum-v1").describe()
    mean = Model.ensemble_of(
        [_constant_policy(pendulum, [-0.2]), _constant_policy(pendulum, [0.4])]
    )
    np.testing.assert_allclose(mean.act(np.zeros((3, 3), np.float32)), 0.1, rtol=1e-6)
    cartpole = EnvSpec("CartPole-v1").describe()
    logits = [[math.log(0.999), math.log(0.001)], *[[math.log(0.1), math.log(0.9)]] * 2]
    vote = Model.ensemble_of([_constant_policy(cartpole, o) for o in logits])
    assert vote.act(np.zeros((2, 4), np.float32)).tolist() == [1, 1]
    assert np.mean(logits, axis=0).argmax() == 0


def test_a_cloned_ensemble_starts_from_the_single_policy_and_acts_in_rollouts(
    cartpole_run, tmp_path
):
    demos, truth = io.read_demos(cartpole_run.demos), io.read_demo_actions(cartpole_run.withheld)
    obs = demos.obs[demos.transition_rows()[0]]
    args = dict(config=FAST_TRAIN, seed=5)
    single, _ = behavioral_clone(demos.env, obs, truth.actions, arch=LINEAR, **args)
    three, metrics = behavioral_clone(
        demos.env, obs, truth.actions, arch=replace(LINEAR, ensemble=3), **args
    )
    assert metrics["ensemble"] == 3 and len(three.others) == 2
    for (w0, b0), (w, b) in zip(three.members()[0].layers, single.layers, strict=True):
        assert np.array_equal(w0, w) and np.array_equal(b0, b)  # member 0 is the single policy
    io.write_model(tmp_path / "policy.safetensors", three)
    back = io.read_model(tmp_path / "policy.safetensors", role=ROLE_POLICY)
    x = back.features(obs)
    expected = np.mean([softmax_of(m, x) for m in three.members()], axis=0).argmax(axis=-1)
    assert np.array_equal(back.act(x), expected)
    _, result = evaluate(back, EvaluateSettings(episodes=3), None)
    assert result.episodes == 3


def softmax_of(model: Model, x: np.ndarray) -> np.ndarray:
    z = model.forward(x)
    e = np.exp(z - z.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)
