"""Reacher: continuous actions and agent-specific features, with the committed expert."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bco import io
from bco.envs import parse_indices
from bco.io import config
from bco.models import Architecture, TrainConfig
from bco.settings import DemosSettings
from bco.stages.demos import record_demos
from bco.stages.explore import ExploreSettings, explore
from bco.stages.inverse_model import fit_inverse_model

from . import claims
from .conftest import REPO

# Reacher-v5's observation, from gymnasium's documentation: 0-1 cos(joint angles), 2-3 sin,
# 4-5 target x, y, 6-7 joint velocities, 8-9 fingertip - target x, y.
TASK_FEATURES = (4, 5, 8, 9)
ARM_FEATURES = (0, 1, 2, 3, 6, 7)


@pytest.fixture(scope="module")
def reacher():
    params = config.settings_for(REPO / "params.yaml", "reacher")
    spec = params.env_spec()
    indices = parse_indices(params.inverse_model.agent_features, 10)
    exploration = explore(spec, ExploreSettings(strategy="fixed", steps=5000, seed=0))
    arch = Architecture((100, 100), "leaky_relu")
    train = TrainConfig(
        learning_rate=1e-3, batch_size=64, max_epochs=300, patience=30, val_fraction=0.3
    )
    model, metrics = fit_inverse_model(exploration, indices, arch=arch, config=train, seed=0)
    return params, indices, model, metrics


def test_params_declare_only_the_arms_features(reacher):
    _, indices, model, metrics = reacher
    assert indices == ARM_FEATURES
    assert not set(indices) & set(TASK_FEATURES)
    assert model.input_indices == ARM_FEATURES  # recorded in the model's metadata
    assert metrics["agent_indices"] == list(ARM_FEATURES)
    assert model.layers[0][0].shape[1] == 2 * len(ARM_FEATURES)


def test_inverse_model_output_ignores_the_target(reacher):
    _, _, model, _ = reacher
    t = explore(model.env.spec, ExploreSettings(strategy="fixed", steps=300, seed=7))
    obs, next_obs = t.obs.copy(), t.next_obs.copy()
    rng = np.random.default_rng(3)
    for a in (obs, next_obs):
        a[:, list(TASK_FEATURES)] = rng.normal(size=(len(a), len(TASK_FEATURES))) * 100
    np.testing.assert_array_equal(
        model.forward(model.features(t.obs, t.next_obs)),
        model.forward(model.features(obs, next_obs)),
    )


def test_inverse_model_recovers_expert_torques(reacher):
    """Trained on random torques only, it labels the expert's demos far better than guessing.
    10 seeds of exploration, fit and demos, AVX2 and default kernels (scripts/test_margins.py,
    reacher_inverse_model): the smaller per-dimension correlation 0.55 to 0.95 (mean 0.83,
    s.d. 0.12), the error 0.27 to 0.64 of guessing's (mean 0.44, s.d. 0.11); the bounds lie
    3.6 and 3.9 s.d. from those means, beyond the worst of the 20 runs."""
    _, _, model, _ = reacher
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    demos, true = record_demos(expert, DemosSettings(episodes=10, seed=100, max_transitions=50))
    rows_t, rows_t1 = demos.transition_rows()
    pred = model.act(model.features(demos.obs[rows_t], demos.obs[rows_t1]))
    # The expert's torques are small (std about 0.07 of a [-1, 1] range), so the test is whether
    # the inferred torques track the true ones, dimension by dimension.
    tracking = claims.torque_tracking(pred, true.actions)
    assert tracking["min_corr"] > 0.4, tracking
    assert tracking["error_over_guess"] < 0.85, tracking


def test_reacher_rollouts_ignore_worker_count():
    """Lock-step batches are fixed per task, so continuous rollouts repeat for any --workers."""
    from bco.rollout import run_episodes

    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    one = run_episodes(expert.env, expert, 25, seed=3, workers=1)
    two = run_episodes(expert.env, expert, 25, seed=3, workers=2)
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.actions, b.actions)
    stochastic = run_episodes(expert.env, expert, 12, seed=3, deterministic=False, workers=2)
    again = run_episodes(expert.env, expert, 12, seed=3, deterministic=False, workers=1)
    np.testing.assert_array_equal(stochastic[11].actions, again[11].actions)


def test_one_inverse_model_serves_demos_of_other_targets(cli, reacher, tmp_path):
    """The paper's transfer point: trained once on the arm alone, the IDM labels demos reaching
    for targets it never saw, and `--model` applies it to them as a shared file."""
    model = reacher[2]
    idm = tmp_path / "shared_idm.safetensors"
    io.write_model(idm, model)
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    targets: dict[int, set] = {}
    for seed in (100, 7000):  # two demo sets, each episode with its own random target
        demos, true = record_demos(
            expert, DemosSettings(episodes=10, seed=seed, max_transitions=50)
        )
        io.write_demos(tmp_path / f"demos{seed}.parquet", demos)
        out = tmp_path / f"inferred{seed}.parquet"
        r = cli("infer-demo-actions", "--demos", str(tmp_path / f"demos{seed}.parquet"),
                "--model", str(idm), "--agent-features", "0-3,6-7", "--out", str(out))  # fmt: skip
        assert r.code == 0, r.err
        assert "mean predicted std" in r.err and "confidence" not in r.err  # continuous actions
        inferred = io.read_inferred(out).actions
        tracking = claims.torque_tracking(inferred, true.actions)  # bound: as in the test above
        assert tracking["min_corr"] > 0.4, (seed, tracking)
        starts = demos.obs[demos.frame_index == 0][:, 4:6]
        targets[seed] = {tuple(np.round(t, 4).tolist()) for t in starts}
    assert not targets[100] & targets[7000]  # no target of one set appears in the other


def test_shared_model_mismatches_are_refused_with_what_differs(cli, reacher, tmp_path):
    _, _, model, _ = reacher
    idm = tmp_path / "idm.safetensors"
    io.write_model(idm, model)
    expert = io.read_model(REPO / "data/experts/reacher/policy.safetensors", role="expert")
    demos, _ = record_demos(expert, DemosSettings(episodes=1, seed=100, max_transitions=10))
    path = tmp_path / "demos.parquet"
    io.write_demos(path, demos)

    r = cli("infer-demo-actions", "--demos", str(path), "--model", str(idm),
            "--agent-features", "all", "--out", str(tmp_path / "x.parquet"))  # fmt: skip
    assert r.code == 2 and "sees features [0, 1, 2, 3, 6, 7], not the expected" in r.err

    other = dataclasses.replace(demos, env=dataclasses.replace(
        demos.env, env_kwargs={"reward_control_weight": 0.5}))  # fmt: skip
    io.write_demos(tmp_path / "other.parquet", other)
    r = cli("infer-demo-actions", "--demos", str(tmp_path / "other.parquet"), "--model", str(idm),
            "--out", str(tmp_path / "x.parquet"))  # fmt: skip
    assert r.code == 2 and "environment kwargs {} vs {'reward_control_weight': 0.5}" in r.err

    broken = dataclasses.replace(model, input_std=np.zeros_like(model.input_std))
    io.write_model(tmp_path / "broken.safetensors", broken)
    broken_path = tmp_path / "broken.safetensors"
    r = cli("infer-demo-actions", "--demos", str(path), "--model", str(broken_path),
            "--out", str(tmp_path / "x.parquet"))  # fmt: skip
    assert r.code == 2 and "normalisation input.std has values <= 0" in r.err
    assert not (tmp_path / "x.parquet").exists() and "Traceback" not in r.err
