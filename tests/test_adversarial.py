"""GAIL, GAIfO and FEM: the reward classes, the shared TRPO loop, interaction counting, the CLI."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import yaml

from bco import io
from bco.baselines.adversarial import AdversarialRun, expert_transitions, train_adversarial
from bco.baselines.rewards import Discriminator, LinearFeatureReward, RewardBatch, RewardInputs
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.settings import AdversarialSettings
from bco.stages.evaluate import EvaluateSettings, evaluate

from .conftest import REPO

CARTPOLE_TRPO = yaml.safe_load((REPO / "params.yaml").read_text())["domains"]["cartpole"]["expert"][
    "hyperparams"
]
INFO = EnvSpec("CartPole-v1").describe()


def _batch(rng: np.random.Generator, n: int, centre: float) -> RewardBatch:
    obs = rng.normal(centre, 0.3, size=(n, 4))
    return RewardBatch(obs, rng.integers(0, 2, size=n), obs + rng.normal(0, 0.05, size=(n, 4)))


def test_discriminator_rewards_demonstrator_like_inputs_with_either_sign():
    rng = np.random.default_rng(0)
    expert, agent = _batch(rng, 512, 1.0), _batch(rng, 512, -1.0)
    for positive in (True, False):
        inputs = RewardInputs(INFO, expert, "state_transition")
        disc = Discriminator(inputs, (32,), 1e-2, 20, 128, seed=0, positive=positive)
        stats = disc.update(expert, agent)
        r_expert, r_agent = disc.reward(expert), disc.reward(agent)
        assert stats["disc_accuracy"] > 0.9
        assert r_expert.mean() > r_agent.mean() + 1.0
        assert (r_expert >= 0).all() if positive else (r_expert <= 0).all()


def test_fem_weights_point_from_policy_to_demonstrator_features():
    rng = np.random.default_rng(1)
    expert, agent = _batch(rng, 400, 0.5), _batch(rng, 400, -0.5)
    fem = LinearFeatureReward(RewardInputs(INFO, expert, "state_action"), expert, decay=0.9)
    stats = fem.update(expert, agent)
    assert stats["feature_gap"] > 0
    assert np.linalg.norm(fem.w) == pytest.approx(1.0)
    assert fem.reward(expert).mean() > fem.reward(agent).mean()
    assert fem.reward(expert).min() >= -1e-9  # shifted non-negative on the demonstrator's data


def test_gaifo_needs_no_actions_and_gail_refuses_without_them(cartpole_run):
    demos = io.read_demos(cartpole_run.demos)
    sprime = expert_transitions("gaifo", demos, None)
    assert len(sprime) > 0 and np.array_equal(sprime.obs[1:3], demos.obs[1:3])
    with pytest.raises(BcoError, match="true actions"):
        expert_transitions("gail", demos, None)
    with pytest.raises(BcoError, match="unknown method"):
        AdversarialRun.of("airl", AdversarialSettings(), obs_dim=4)


def test_gail_learns_cartpole_and_counts_every_interaction(cartpole_run):
    """From a policy that falls at once (seed 1: return about 9), GAIL learns to balance.
    The interaction counts are exact. How far one run gets varies with the seed and the CPU's
    rounding (a last-bit change once moved this run from 0.994 to 0.691): over training seeds
    1 to 5 (scripts/test_margins.py, gail_cartpole) the final score was 0.75 to 1.00 (mean
    0.93, s.d. 0.10), the untrained start -0.03 (0.21 for one seed). The bound 0.5 lies 4 s.d.
    below that mean and far above the untrained policy."""
    demos = io.read_demos(cartpole_run.demos)
    true = io.read_demo_actions(cartpole_run.withheld)
    reference = io.read_reference(cartpole_run.expert_summary)
    settings = AdversarialRun.of(
        "gail",
        AdversarialSettings(timesteps=60_000, eval_every=20_000, eval_episodes=5, seed=1),
        demos.env.obs_dim,
    )
    model, result = train_adversarial(
        settings, demos, true, hyperparams=CARTPOLE_TRPO, reference=reference
    )
    curve, metrics = result.curve, result.metrics
    assert curve[0]["post_demo_interactions"] == 0 and curve[0]["normalized_score"] < 0.1
    steps = [p["post_demo_interactions"] for p in curve]
    assert steps == sorted(steps) and steps[-1] == metrics["post_demo_interactions"]
    rollout = CARTPOLE_TRPO["n_steps"] * CARTPOLE_TRPO["n_envs"]
    assert metrics["post_demo_interactions"] == -(-60_000 // rollout) * rollout
    assert metrics["pre_demo_interactions"] == 0 and metrics["uses_true_actions"]
    assert metrics["evaluation_interactions"] == curve[-1]["evaluation_interactions"] > 0
    _, final = evaluate(model, EvaluateSettings(episodes=20, seed=1_000_000), reference)
    assert final.normalized_score >= 0.5, final


def test_imitate_cli_writes_policy_metrics_and_curve(cli, cartpole_run, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(cartpole_run.folder, folder)
    (folder / "demo_actions.withheld.parquet").unlink()  # GAIfO must not need it
    args = ["--demos", str(folder / "demos.parquet"), "--timesteps", "1024"]
    args += ["--eval-every", "1024", "--eval-episodes", "2"]
    args += ["--expert-summary", str(cartpole_run.expert_summary), "--seed", "1"]
    r = cli("imitate", "gaifo", *args)
    assert r.code == 0, r.err
    metrics = json.loads((folder / "metrics" / "gaifo.json").read_text())
    curve = json.loads((folder / "metrics" / "gaifo.curve.json").read_text())["curve"]
    assert metrics["baseline"] == "gaifo" and not metrics["uses_true_actions"]
    assert [p["post_demo_interactions"] for p in curve] == [0, 1024]
    policy = io.read_model(folder / "gaifo" / "policy.safetensors")
    assert policy.role == "policy" and policy.env.env_id == "CartPole-v1"

    r = cli("imitate", "gail", *args)
    assert (
        r.code == 2 and r.err.strip().startswith("error:") and len(r.err.strip().splitlines()) == 1
    )
    assert not (folder / "gail").exists()
    r = cli("imitate", "airl", *args)
    assert r.code == 2 and "unknown method" in r.err
    r = cli("imitate", "gaifo", *args, "--generator", "params.yaml:domains.nope")
    assert r.code == 2 and "nope" in r.err


def test_same_seed_same_policy_bytes(cartpole_run, tmp_path):
    """DVC's cache is honest only if a rerun gives the same outputs."""
    demos = io.read_demos(cartpole_run.demos)
    true = io.read_demo_actions(cartpole_run.withheld)
    reference = io.read_reference(cartpole_run.expert_summary)
    settings = AdversarialRun.of(
        "gail",
        AdversarialSettings(timesteps=2048, eval_every=1024, eval_episodes=2, seed=3),
        demos.env.obs_dim,
    )
    paths = []
    for i in range(2):
        model, _ = train_adversarial(
            settings, demos, true, hyperparams=CARTPOLE_TRPO, reference=reference
        )
        paths.append(tmp_path / f"p{i}.safetensors")
        io.write_model(paths[-1], model)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_reward_features_hide_the_other_observation_entries():
    rng = np.random.default_rng(2)
    expert, agent = _batch(rng, 256, 1.0), _batch(rng, 256, -1.0)
    inputs = RewardInputs(INFO, expert, "state_transition", indices=(0, 2))
    disc = Discriminator(inputs, (8,), 1e-2, 2, 64, seed=0)
    assert disc.net[0].in_features == 4  # (s, s') on two features each
    disc.update(expert, agent)
    noisy = RewardBatch(agent.obs.copy(), agent.actions, agent.next_obs.copy())
    noisy.obs[:, [1, 3]] = rng.normal(size=(256, 2)) * 100
    noisy.next_obs[:, [1, 3]] = rng.normal(size=(256, 2)) * 100
    assert np.array_equal(disc.reward(noisy), disc.reward(agent))


def test_batched_relabelling_normalises_rewards_as_vecnormalize_does():
    """The learned reward goes into TRPO's buffer once per rollout; its normalisation must be
    VecNormalize's own, step by step (running variance of the discounted return, resets at
    episode ends), as if VecNormalize had seen each reward when it happened."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from bco.baselines.adversarial import _Relabel

    rng = np.random.default_rng(0)
    steps, n_envs = 300, 2
    rewards = rng.normal(1.0, 2.0, size=(steps, n_envs)).astype(np.float32)  # as envs hand them
    dones = rng.random((steps, n_envs)) < 0.05
    venv = VecNormalize(DummyVecEnv([lambda: __import__("gymnasium").make("CartPole-v1")] * 2))
    reference = []
    for t in range(steps):  # VecNormalize's own bookkeeping on the same reward stream
        venv._update_reward(rewards[t])
        reference.append(venv.normalize_reward(rewards[t]))
        venv.returns[dones[t]] = 0
    theirs = VecNormalize(DummyVecEnv([lambda: __import__("gymnasium").make("CartPole-v1")] * 2))
    relabel = _Relabel(reward_model=None, vecnorm=theirs)  # type: ignore[arg-type]
    first = relabel._normalized(rewards[:120], dones[:120])  # two rollouts carry the state over
    second = relabel._normalized(rewards[120:], dones[120:])
    np.testing.assert_array_equal(np.concatenate([first, second]), np.array(reference))
    assert theirs.norm_reward is False  # VecNormalize itself now only normalises observations


@pytest.mark.parametrize(
    ("env_id", "activation"),
    [("Reacher-v5", "relu"), ("Reacher-v5", "tanh"), ("CartPole-v1", "tanh")],
)
def test_the_generators_fisher_product_is_sb3_contribs_hessian_vector_product(env_id, activation):
    """The closed-form Fisher-vector product (continuous actions; ReLU and tanh MLPs) and the
    fallback (discrete) give sb3-contrib's own product, on the policy of every update."""
    import torch
    from sb3_contrib import TRPO

    from bco.baselines.generator import fisher_trpo
    from bco.experts import build_trpo

    hyper = {"policy": "MlpPolicy", "n_envs": 2, "n_steps": 64, "batch_size": 64,
             "normalize": True, "policy_kwargs": {"log_std_init": -1, "activation_fn": activation,
             "net_arch": {"pi": [32, 32], "vf": [32]}}}  # fmt: skip
    algo, _ = build_trpo(EnvSpec(env_id), hyper, seed=0, algo_class=fisher_trpo())
    errors: list[float] = []

    def both(params, grad_kl, vector, retain_graph=True):
        theirs = TRPO.hessian_vector_product(algo, params, grad_kl, vector, retain_graph=True)
        ours = type(algo).hessian_vector_product(algo, params, grad_kl, vector, retain_graph)
        errors.append(float((ours - theirs).abs().max() / theirs.abs().max()))
        return theirs

    algo.hessian_vector_product = both
    torch.manual_seed(0)
    algo.learn(total_timesteps=3 * 128)
    assert algo._fisher.applies() == (env_id == "Reacher-v5")
    assert len(errors) >= 3 * 2  # every update: at least one CG step and the step size
    assert max(errors) < 1e-5, max(errors)
