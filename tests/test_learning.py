"""The method works: inferred actions match the withheld ones, BCO(0) imitates the expert, the
Gaussian head learns continuous inverse dynamics, and the inverse model sees only agent features."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bco import io, optim, training
from bco.analysis.audit import score_inferred_actions
from bco.envs import ActionSpace, EnvSpec
from bco.models import Architecture, TrainConfig
from bco.stages.clone import behavioral_clone
from bco.stages.evaluate import EvaluateSettings, evaluate
from bco.stages.explore import ExploreSettings, explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.training import _split, train_max_likelihood

from .conftest import FAST_TRAIN, LINEAR


@pytest.fixture(scope="module")
def cartpole_bco0(cartpole_run):
    transitions = io.read_transitions(cartpole_run.exploration)
    idm, idm_metrics = fit_inverse_model(
        transitions, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0
    )
    demos = io.read_demos(cartpole_run.demos)
    inferred = infer_demo_actions(demos, idm, model_sha256="test")
    policy, _ = behavioral_clone(
        demos.env, inferred.obs, inferred.actions, arch=LINEAR, config=FAST_TRAIN, seed=0
    )
    return idm, idm_metrics, inferred, policy


def test_inverse_model_infers_cartpole_demo_actions(cartpole_bco0, cartpole_run):
    _, idm_metrics, inferred, _ = cartpole_bco0
    score = score_inferred_actions(inferred, io.read_demo_actions(cartpole_run.withheld))
    assert score["transitions"] == 600
    assert score["accuracy"] >= 0.95, score
    assert idm_metrics["val_accuracy"] >= 0.95
    # The audit file carries probabilities that sum to one, and confidence = max probability.
    assert inferred.probs is not None
    np.testing.assert_allclose(inferred.probs.sum(axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(inferred.confidence, inferred.probs.max(axis=1))


def test_bco0_cartpole_matches_expert_and_beats_random(cartpole_bco0, cartpole_run):
    """10 seeds of this fixture's run, AVX2 and default kernels (scripts/test_margins.py,
    cartpole_bco0): inference accuracy 1.0 in all 20 runs, policy score 0.90 to 1.00 (s.d.
    0.035) on 20 episodes; the bound is 4 s.d. below the worst run."""
    *_, policy = cartpole_bco0
    reference = io.read_reference(cartpole_run.expert_summary)
    _, metrics = evaluate(policy, EvaluateSettings(episodes=20, seed=123), reference)
    assert metrics.normalized_score >= 0.75, metrics
    assert metrics.mean_return > reference.random_return + 100


def test_a_policy_that_learned_nothing_useful_scores_below_random(cartpole_run):
    """The score is not a constant: cloned from one constant label (always push left), the
    policy falls within about ten steps, as the known answer says (a normalized score just
    below 0). Labels merely shuffled are no such answer: a linear policy on random labels
    balanced for 0.56 and 0.64 in 2 of 10 seeds."""
    demos = io.read_demos(cartpole_run.demos)
    rows, _ = demos.transition_rows()
    left = np.zeros(len(rows), dtype=np.int64)
    policy, _ = behavioral_clone(
        demos.env, demos.obs[rows], left, arch=LINEAR, config=FAST_TRAIN, seed=0
    )
    reference = io.read_reference(cartpole_run.expert_summary)
    _, metrics = evaluate(policy, EvaluateSettings(episodes=20, seed=5), reference)
    assert metrics.normalized_score < 0.05
    assert metrics.mean_return < 15


def test_gaussian_inverse_model_learns_pendulum():
    """Continuous actions: Pendulum's torque is recoverable from (s, s'); the IDM finds it.
    One run's RMSE varies widely with the seed (10 seeds, AVX2 and default kernels,
    scripts/test_margins.py: 0.03 to 0.18 of the mean-guess RMSE, mean 0.10, s.d. 0.05; the
    learned std 0.06 to 0.14 of it), so the claim is on the median of three seeds: 0.25 is
    above the worst single run and 4 s.d. of a three-seed median above the mean."""
    rmse, std = [], []
    for seed in range(3):
        data = explore(
            EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=4000, seed=seed)
        )
        arch = Architecture((64, 64), "leaky_relu")
        model, metrics = fit_inverse_model(data, (0, 1, 2), arch=arch, config=FAST_TRAIN, seed=seed)
        held_out = explore(
            EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=500, seed=99 + seed)
        )
        pred = model.act(model.features(held_out.obs, held_out.next_obs))
        baseline = float(held_out.actions.std())  # predicting the mean action
        rmse.append(float(np.sqrt(((pred - held_out.actions) ** 2).mean())) / baseline)
        std.append(metrics["std"][0] / baseline)
    assert np.median(rmse) < 0.25, rmse
    assert max(std) < 0.5, std  # the learned std shrank with the fit


def test_inverse_model_never_sees_task_features(cartpole_run):
    """Only the declared agent-specific indices reach the model: others can be anything."""
    t = io.read_transitions(cartpole_run.exploration)
    model, _ = fit_inverse_model(t, (1, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    assert model.input_indices == (1, 3)
    assert model.layers[0][0].shape[1] == 4  # (s^a, s^a' - s^a) for two features
    scrambled_obs, scrambled_next = t.obs.copy(), t.next_obs.copy()
    rng = np.random.default_rng(1)
    for a in (scrambled_obs, scrambled_next):
        a[:, [0, 2]] = rng.normal(size=(len(a), 2)) * 1e3
    np.testing.assert_array_equal(
        model.forward(model.features(t.obs, t.next_obs)),
        model.forward(model.features(scrambled_obs, scrambled_next)),
    )


def test_training_numpy_forward_matches_torch():
    import torch

    from bco.training import _TorchMlp

    torch.manual_seed(0)
    arch = Architecture((5, 3), "leaky_relu")
    net = _TorchMlp(4, 2, arch, gaussian=False)
    x = torch.randn(7, 4)
    from bco.models import INPUT_STATE, Model

    model = Model(
        role="policy",
        env=EnvSpec("CartPole-v1").describe(),
        architecture=arch,
        input_kind=INPUT_STATE,
        input_indices=(0, 1, 2, 3),
        input_mean=np.zeros(4, np.float32),
        input_std=np.ones(4, np.float32),
        layers=[(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in net.linears()],
    )
    np.testing.assert_allclose(model.forward(x.numpy()), net.net(x).detach().numpy(), atol=1e-5)


def test_bc_baseline_clones_the_true_actions(cli, cartpole_run, tmp_path):
    """BC reads the withheld actions (BCO never does) and, on CartPole, matches the expert
    (10 seeds of this fixture, scripts/test_margins.py: 0.90 to 1.00, as BCO(0); the bound is
    4 s.d. below the worst seed)."""
    out, metrics = tmp_path / "bc.safetensors", tmp_path / "bc.json"
    r = cli("bc", "--demos", str(cartpole_run.demos), "--true-actions", str(cartpole_run.withheld),
            "--max-epochs", "200", "--patience", "10", "--out", str(out),
            "--metrics-out", str(metrics))  # fmt: skip
    assert r.code == 0, r.err
    m = json.loads(metrics.read_text())
    assert m["baseline"] == "bc" and m["pre_demo_interactions"] == m["post_demo_interactions"] == 0
    policy = io.read_model(out, role="policy")
    reference = io.read_reference(cartpole_run.expert_summary)
    _, scores = evaluate(policy, EvaluateSettings(episodes=20, seed=5), reference)
    assert scores.normalized_score >= 0.75


def test_cosine_schedule_anneals_away_the_noise_of_a_high_learning_rate():
    """A known answer: a linear-Gaussian problem, whose maximum-likelihood fit has a closed form
    (least squares, residual variance). At a learning rate too high to settle, a constant rate
    stays above that optimum's validation loss by its gradient noise; cosine annealing reaches
    it. Three seeds (AVX2): cosine within 0.0043 of the optimum, constant 0.035 to 0.064
    above it. The model header records a cosine schedule, and leaves the constant one out (models
    trained before the setting keep their bytes)."""
    space = ActionSpace(kind="continuous", low=(-10.0, -10.0), high=(10.0, 10.0))
    for seed in range(3):
        rng = np.random.default_rng(seed)
        x = rng.normal(size=(2000, 4)).astype(np.float32)
        y = x @ rng.normal(size=(4, 2)) + 0.1 * rng.normal(size=(2000, 2))
        train, val = _split(len(x), 0.3, seed)
        weights, *_ = np.linalg.lstsq(np.c_[x[train], np.ones(len(train))], y[train], rcond=None)
        variance = (y[train] - np.c_[x[train], np.ones(len(train))] @ weights).var(axis=0)
        residual = y[val] - np.c_[x[val], np.ones(len(val))] @ weights
        optimum = (0.5 * (residual**2 / variance + np.log(2 * np.pi * variance))).sum(1).mean()
        excess = {}
        for schedule in ("constant", "cosine"):
            config = TrainConfig(0.05, 32, 30, 30, 0.3, lr_schedule=schedule)
            result = train_max_likelihood(
                x, y, action_space=space, arch=Architecture(), config=config, seed=seed
            )
            excess[schedule] = result.metrics["val_loss"] - optimum
        assert abs(excess["cosine"]) < 0.02, (seed, excess)
        assert excess["constant"] > excess["cosine"] + 0.01, (seed, excess)
    for schedule, recorded in (("constant", False), ("cosine", True)):
        config = TrainConfig(0.01, 32, 2, 2, 0.3, lr_schedule=schedule)
        assert ("lr_schedule" in training._recorded(config)) is recorded


@pytest.mark.parametrize("schedule", ["constant", "cosine"])
def test_adam_takes_torchs_steps_to_the_last_bit(schedule):
    """bco's Adam and cosine schedule against torch.optim's on the same batches: the same
    weights, bit for bit, over a whole schedule (an unused parameter, which gets no gradient,
    is left alone by both)."""
    import torch

    def net() -> tuple[torch.nn.Module, list[torch.nn.Parameter]]:
        torch.manual_seed(0)
        mlp = torch.nn.Sequential(
            torch.nn.Linear(6, 16), torch.nn.LeakyReLU(), torch.nn.Linear(16, 3)
        )
        return mlp, [*mlp.parameters(), torch.nn.Parameter(torch.ones(2))]

    steps = 200
    x = torch.randn(500, 6, generator=torch.Generator().manual_seed(1))
    y = torch.randint(0, 3, (500,), generator=torch.Generator().manual_seed(2))
    ours, theirs = net(), net()
    opts = [optim.Adam(ours[1], lr=0.01), torch.optim.Adam(theirs[1], lr=0.01)]
    cosine = schedule == "cosine"
    schedules = [
        optim.CosineAnnealing(opts[0], steps) if cosine else None,
        torch.optim.lr_scheduler.CosineAnnealingLR(opts[1], steps) if cosine else None,
    ]
    order = torch.Generator().manual_seed(3)
    for _ in range(steps):
        batch = torch.randperm(500, generator=order)[:32]
        for (mlp, _), opt, sched in zip((ours, theirs), opts, schedules, strict=True):
            loss = torch.nn.functional.cross_entropy(mlp(x[batch]), y[batch])
            opt.zero_grad()
            loss.backward()
            opt.step()
            if sched is not None:
                sched.step()
    for mine, torchs in zip(ours[1], theirs[1], strict=True):
        assert torch.equal(mine, torchs)
    assert not torch.equal(ours[1][0], net()[1][0])  # it trained
    assert torch.equal(ours[1][-1], torch.ones(2))


def test_training_never_imports_the_torch_compiler():
    """torch.optim's optimizers import torch._dynamo on first use, a cost each training command
    would pay again; bco's training does without it."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from bco.envs import ActionSpace\n"
        "from bco.models import Architecture, TrainConfig\n"
        "from bco.training import train_max_likelihood\n"
        "x = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)\n"
        "train_max_likelihood(x, (x[:, 0] > 0).astype(int), action_space=ActionSpace("
        "kind='discrete', n=2), arch=Architecture(), config=TrainConfig(0.01, 32, 3, 3, 0.3,"
        " lr_schedule='cosine'), seed=0)\n"
        "assert 'torch._dynamo' not in sys.modules, 'torch._dynamo imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
