"""The forward-form inverse model (`inverse_model.form: forward`): a Gaussian forward model of the
state's change per action, inverted by Bayes' rule. Known answers: on linear dynamics it learns
the dynamics themselves and labels transitions far from every explored state right; its numpy
logits are the torch network's and its training loss the Gaussian likelihood; its files
round-trip, and every other model's header stays as it was."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors import safe_open

from bco import io
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.models import FORM_FORWARD, Architecture, TrainConfig
from bco.stages.explore import ExploreSettings, explore
from bco.stages.inverse_model import fit_inverse_model
from bco.training import _TorchMlp
from bco.types import Transitions

ACROBOT = EnvSpec("Acrobot-v1").describe()  # 6 state features, 3 discrete actions
FORWARD_LINEAR = Architecture((), form=FORM_FORWARD)
TRAIN = TrainConfig(1e-2, 64, 200, 200, 0.3, lr_schedule="cosine")
DRIFT = np.random.default_rng(7).normal(scale=0.3, size=(6, 6))
EFFECT = np.array([[-0.5, 0, 0, 0, 0.2, 0], [0] * 6, [0.5, 0, 0, 0, -0.2, 0]])


def _linear_transitions(obs: np.ndarray, actions: np.ndarray) -> Transitions:
    """Transitions of the dynamics s' - s = DRIFT s + EFFECT[a], observed with a little noise."""
    rng = np.random.default_rng(len(obs))
    change = obs @ DRIFT.T + EFFECT[actions] + rng.normal(scale=0.01, size=obs.shape)
    n = len(obs)
    return Transitions(
        env=ACROBOT,
        episode_index=np.zeros(n, np.int64),
        frame_index=np.arange(n),
        obs=obs.astype(np.float32),
        actions=actions,
        next_obs=(obs + change).astype(np.float32),
        rewards=np.zeros(n, np.float32),
        terminated=np.zeros(n, bool),
        truncated=np.zeros(n, bool),
        policy=["random"] * n,
    )


@pytest.fixture(scope="module")
def linear_fit():
    rng = np.random.default_rng(0)
    explored = _linear_transitions(rng.normal(size=(2000, 6)), rng.integers(0, 3, 2000))
    model, metrics = fit_inverse_model(
        explored, tuple(range(6)), arch=FORWARD_LINEAR, config=TRAIN, seed=0
    )
    return explored, model, metrics


def test_it_learns_linear_dynamics_and_labels_far_from_the_exploration(linear_fit):
    """A linear forward model holds the true dynamics, so its maximum-likelihood fit is them
    (the known answer): far from every explored state (4 standard deviations off), where the
    drift is larger than any action's effect, every label is right and each action's predicted
    change is the true one. Over 10 other seeds of data and network (AVX2 and default kernels)
    every label was right and the worst predicted change was 0.019 off, against the 0.05 bound."""
    _, model, metrics = linear_fit
    assert metrics["val_accuracy"] == 1.0
    rng = np.random.default_rng(1)
    far = _linear_transitions(4.0 + rng.normal(size=(500, 6)), rng.integers(0, 3, 500))
    logits = model.forward(model.features(far.obs, far.next_obs))
    assert (logits.argmax(axis=1) == far.actions).all()
    # Each action's mean change, read out of the network in the normalised space.
    x = (model.features(far.obs, far.next_obs) - model.input_mean) / model.input_std
    ((weight, bias),) = model.layers
    means = (x[:, :6] @ weight.T + bias).reshape(-1, 3, 6) * model.input_std[6:]
    means += model.input_mean[6:]
    truth = far.obs @ DRIFT.T
    for action in range(3):
        np.testing.assert_allclose(means[:, action], truth + EFFECT[action], atol=0.05)
    assert model.architecture.describe() == "linear, forward model"


def test_numpy_logits_are_the_torch_networks_and_the_loss_is_the_gaussian_likelihood():
    torch.manual_seed(0)
    arch = Architecture((5, 3), "leaky_relu", form=FORM_FORWARD)
    net = _TorchMlp(12, 3, arch, gaussian=False, change_dim=6)
    with torch.no_grad():
        net.log_std.copy_(torch.linspace(-1.0, 0.5, 6))
    x, y = torch.randn(9, 12), torch.randint(0, 3, (9,))
    from bco.models import INPUT_TRANSITION, Model

    model = Model(
        role="inverse_model",
        env=ACROBOT,
        architecture=arch,
        input_kind=INPUT_TRANSITION,
        input_indices=tuple(range(6)),
        input_mean=np.zeros(12, np.float32),
        input_std=np.ones(12, np.float32),
        layers=[(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in net.linears()],
        log_std=net.log_std.detach().numpy(),
    )
    out = net.outputs(x).detach()
    np.testing.assert_allclose(model.forward(x.numpy()), out.numpy(), rtol=1e-5, atol=1e-5)
    means = net.net(x[:, :6]).detach().view(9, 3, 6)[torch.arange(9), y]
    gaussian = torch.distributions.Normal(means, net.log_std.detach().exp())
    expected = -gaussian.log_prob(x[:, 6:]).sum(dim=1)
    torch.testing.assert_close(net.nll(x, y).detach(), expected, rtol=1e-5, atol=1e-5)


def test_its_file_round_trips_and_other_headers_keep_their_bytes(linear_fit, tmp_path):
    explored, model, _ = linear_fit
    path = tmp_path / "forward.safetensors"
    io.write_model(path, model)
    back = io.read_model(path, role="inverse_model")
    assert back.architecture == model.architecture
    features = model.features(explored.obs[:50], explored.next_obs[:50])
    np.testing.assert_array_equal(back.forward(features), model.forward(features))
    with safe_open(str(path), framework="numpy") as f:
        assert json.loads(f.metadata()["bco"])["architecture"]["form"] == "forward"
    direct, _ = fit_inverse_model(
        explored, tuple(range(6)), arch=Architecture(()), config=TRAIN, seed=0
    )
    io.write_model(tmp_path / "direct.safetensors", direct)
    with safe_open(str(tmp_path / "direct.safetensors"), framework="numpy") as f:
        assert "form" not in json.loads(f.metadata()["bco"])["architecture"]
        assert "head.log_std" not in f.keys()  # noqa: SIM118 (safe_open API)


def test_a_refit_continues_the_forward_model(linear_fit):
    """BCO(alpha)'s refits start from the model they improve: same form, no worse."""
    explored, model, metrics = linear_fit
    refit, refit_metrics = fit_inverse_model(
        explored,
        tuple(range(6)),
        arch=FORWARD_LINEAR,
        config=TrainConfig(1e-3, 64, 3, 3, 0.3),
        seed=0,
        init=model,
    )
    assert refit.architecture == model.architecture and refit.log_std is not None
    assert refit_metrics["val_loss"] <= metrics["val_loss"]


def pendulum_fit_refused(cli, tmp_path, flags: tuple[str, ...], refusal: str) -> Path:
    """`fit-inverse-model` with `flags` on a Pendulum exploration, refused with `refusal` in one
    line and no model left; the exploration's path."""
    pendulum = explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=50))
    path = tmp_path / "pendulum.parquet"
    io.write_transitions(path, pendulum)
    out = tmp_path / "idm.safetensors"
    r = cli("fit-inverse-model", "--transitions", str(path), "--out", str(out),
            "--metrics-out", str(tmp_path / "m.json"), *flags)  # fmt: skip
    assert r.code != 0 and refusal in r.err
    assert len(r.err.strip().splitlines()) == 1 and not out.exists()
    return path


def test_continuous_actions_are_refused_in_one_line(cli, tmp_path):
    pendulum = explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=50))
    with pytest.raises(BcoError, match="labels discrete actions; Pendulum-v1's are continuous"):
        fit_inverse_model(pendulum, (0, 1, 2), arch=FORWARD_LINEAR, config=TRAIN, seed=0)
    refusal = "are continuous (use form direct)"
    path = pendulum_fit_refused(cli, tmp_path, ("--form", "forward"), refusal)
    r = cli("fit-inverse-model", "--transitions", str(path), "--form", "sideways")
    assert r.code == 2 and "'direct' or 'forward'" in r.err and len(r.err.splitlines()) == 1
