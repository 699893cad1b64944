"""`bco export --to onnx`: onnxruntime acts as bco does, on 1,000 states: the same discrete
actions, continuous ones within 1e-5; single policies, ensembles and the committed experts."""

from __future__ import annotations

import numpy as np
import onnxruntime as ort
import pytest

from bco import io
from bco.envs import EnvSpec
from bco.models import Architecture
from bco.stages.clone import behavioral_clone

from .conftest import FAST_TRAIN, REPO


def _states(env_id: str, n: int = 1000) -> np.ndarray:
    """States from random play, spread by noise so that inputs beyond the data occur too."""
    env = EnvSpec(env_id).make()
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    out = []
    while len(out) < n:
        out.append(obs)
        obs, _, done, cut, _ = env.step(env.action_space.sample())
        if done or cut:
            obs, _ = env.reset(seed=len(out))
    states = np.asarray(out, dtype=np.float32)
    return states + rng.normal(0, 0.5, states.shape).astype(np.float32)


def _policy(env_id: str, hidden: tuple[int, ...], activation: str, ensemble: int):
    info = EnvSpec(env_id).describe()
    states = _states(env_id, 400)
    rng = np.random.default_rng(1)
    if info.action_space.is_discrete:
        actions = (states[:, 0] > states[:, 1]).astype(np.int64)
    else:
        low, high = np.asarray(info.action_space.low), np.asarray(info.action_space.high)
        actions = np.clip(np.tanh(states[:, : len(low)]) * 2, low, high).astype(np.float32)
        actions += rng.normal(0, 0.05, actions.shape).astype(np.float32)
    arch = Architecture(hidden, activation, ensemble=ensemble)
    model, _ = behavioral_clone(info, states, actions, arch=arch, config=FAST_TRAIN, seed=0)
    return model


CASES = {
    "cartpole-linear": ("CartPole-v1", (), "leaky_relu", 1),
    "cartpole-mlp-ensemble": ("CartPole-v1", (16, 16), "tanh", 3),
    "reacher-mlp": ("Reacher-v5", (32, 32), "leaky_relu", 1),
    "reacher-ensemble": ("Reacher-v5", (32,), "relu", 5),
}


def _session(cli, policy_path, tmp_path) -> ort.InferenceSession:
    out = tmp_path / "policy.onnx"
    r = cli("export", str(policy_path), "--to", "onnx", "--out", str(out))
    assert r.code == 0, r.err
    return ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])


def _check(model, session: ort.InferenceSession, states: np.ndarray) -> None:
    ours = model.act(model.features(states))
    (theirs,) = session.run(["action"], {"state": states})
    if model.action_space.is_discrete:
        assert theirs.dtype == np.int64
        assert np.array_equal(theirs, ours)
    else:
        assert theirs.shape == ours.shape
        np.testing.assert_allclose(theirs, ours, rtol=0, atol=1e-5)


@pytest.mark.parametrize("case", CASES)
def test_onnxruntime_acts_as_bco(cli, tmp_path, case):
    env_id, hidden, activation, ensemble = CASES[case]
    model = _policy(env_id, hidden, activation, ensemble)
    path = tmp_path / "policy.safetensors"
    io.write_model(path, model)
    model = io.read_model(path)
    session = _session(cli, path, tmp_path)
    assert [i.name for i in session.get_inputs()] == ["state"]
    _check(model, session, _states(env_id))


@pytest.mark.parametrize("domain", ["cartpole", "mountaincar", "reacher"])
def test_the_committed_experts_export_with_their_normalisation_and_clip(cli, tmp_path, domain):
    path = REPO / "data" / "experts" / domain / "policy.safetensors"
    model = io.read_model(path, role="expert")
    _check(model, _session(cli, path, tmp_path), _states(model.env.env_id))


def test_probabilities_are_the_policy_softmax(cli, tmp_path):
    model = _policy("CartPole-v1", (8,), "leaky_relu", 1)
    path = tmp_path / "p.safetensors"
    io.write_model(path, model)
    states = _states("CartPole-v1", 200)
    (probs,) = _session(cli, path, tmp_path).run(["probabilities"], {"state": states})
    logits = model.forward(model.features(states))
    expected = np.exp(logits - logits.max(1, keepdims=True))
    np.testing.assert_allclose(probs, expected / expected.sum(1, keepdims=True), atol=1e-6)


def test_an_inverse_model_is_refused(cli, tmp_path, cartpole_run):
    from bco.stages.inverse_model import fit_inverse_model

    idm, _ = fit_inverse_model(
        io.read_transitions(cartpole_run.exploration),
        (0, 1, 2, 3),
        arch=Architecture(()),
        config=FAST_TRAIN,
        seed=0,
    )
    path = tmp_path / "idm.safetensors"
    io.write_model(path, idm)
    r = cli("export", str(path), "--to", "onnx", "--out", str(tmp_path / "x.onnx"))
    assert r.code == 2 and "expected" in r.err and not (tmp_path / "x.onnx").exists()
