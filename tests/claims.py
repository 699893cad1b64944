"""The computations behind the tests' learning claims, shared with scripts/test_margins.py,
which runs them over many seeds to measure the spread each test's threshold must clear."""

from __future__ import annotations

from typing import Any

import numpy as np

from bco.analysis.audit import audit_inferred_actions, score_inferred_actions
from bco.envs import ActionSpace, EnvSpec
from bco.models import STD_INPUT, Architecture, TrainConfig
from bco.training import train_max_likelihood
from bco.types import DemoActions, InferredActions

NOISE_LOW, NOISE_HIGH = 0.05, 0.5
"""Noise std of the heteroscedastic problem's targets for x < 0 and x > 0."""
SPACE = ActionSpace(kind="continuous", low=(-5.0,), high=(5.0,))
HEAD_TRAIN = TrainConfig(
    learning_rate=1e-2, batch_size=128, max_epochs=200, patience=20, val_fraction=0.3
)


def heteroscedastic(seed: int, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """y = 2x + noise, x uniform on [-1, 1], the noise std NOISE_LOW left of 0, NOISE_HIGH right."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
    noise = np.where(x > 0, NOISE_HIGH, NOISE_LOW) * rng.standard_normal((n, 1))
    return x, (2 * x + noise).astype(np.float32)


def _tanh_net(result: Any, x: np.ndarray) -> np.ndarray:
    """The outputs of a one-hidden-layer tanh network as train_max_likelihood returns it."""
    (w0, b0), (w1, b1) = result.layers
    return np.tanh((x - result.input_mean) / result.input_std @ w0.T + b0) @ w1.T + b1


def fit_head(x: np.ndarray, y: np.ndarray, std_head: str, seed: int) -> Any:
    """A one-hidden-layer tanh Gaussian model of y given x, with the given std head."""
    arch = Architecture((16,), "tanh", std_head=std_head)
    return train_max_likelihood(x, y, action_space=SPACE, arch=arch, config=HEAD_TRAIN, seed=seed)


def noise_levels(seed: int) -> tuple[float, float, float]:
    """The input head's std at x = -0.5 and x = 0.5, and the fixed head's one std."""
    x, y = heteroscedastic(seed)
    varied = fit_head(x, y, STD_INPUT, seed)
    log_std = _tanh_net(varied, np.array([[-0.5], [0.5]], np.float32))[:, 1]
    fixed = fit_head(x, y, "fixed", seed)
    low, high = np.exp(log_std)
    return float(low), float(high), float(np.exp(fixed.log_std[0]))


AUDIT_POINTS = 20_000
"""Held-out points the audit scores: enough that its statistics sit within a few hundredths of
their expected values (least certain tenth's error over the rest's: 2.0 for a perfect std)."""


def heteroscedastic_audit(seed: int) -> tuple[InferredActions, DemoActions]:
    """The input head's predictions on held-out points of the heteroscedastic problem, as an
    audit file and the true values: the known answer is that its std ranks the errors (the
    noisy half errs ten times more)."""
    x, y = heteroscedastic(seed)
    model = fit_head(x, y, STD_INPUT, seed)
    test_x, test_y = heteroscedastic(seed + 10_000, n=AUDIT_POINTS)
    out = _tanh_net(model, test_x)
    env = EnvSpec("Pendulum-v1").describe()  # any one-dimensional continuous action
    rows = {
        "episode_index": np.zeros(AUDIT_POINTS, np.int64),
        "frame_index": np.arange(AUDIT_POINTS),
    }
    inferred = InferredActions(
        env=env,
        obs=test_x,
        next_obs=test_x,
        actions=out[:, :1].astype(np.float32),
        probs=None,
        std=np.exp(out[:, 1:]).astype(np.float32),
        confidence=np.ones(AUDIT_POINTS, np.float32),
        bco_iteration=0,
        model_sha256="",
        **rows,
    )
    return inferred, DemoActions(env=env, actions=test_y, **rows)


def audit_statistics(seed: int) -> dict[str, Any]:
    """What the tests assert of the heteroscedastic audit (bco.analysis.audit's scores)."""
    inferred, true = heteroscedastic_audit(seed)
    score = score_inferred_actions(inferred, true)
    groups = audit_inferred_actions(inferred, true)["error_by_uncertainty"]
    return {
        "spearman": score["uncertainty_error_spearman"],
        "least_over_rest": score["least_certain_error"] / score["rest_error"],
        "last_tenth_over_first": groups[-1]["mean_error"] / groups[0]["mean_error"],
    }


def weighting_gain(seed: int) -> dict[str, float]:
    """Class 0 labels on every class-1 input with x1 > 0.5 (a sixth of the inputs): held-out
    accuracy of the classifier trained on them unweighted (it learns the wrong region: about
    0.85 is the known answer) and with those labels weighted 0 (about 1)."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(2000, 2)).astype(np.float32)
    clean = (x[:, 0] > 0).astype(np.int64)
    bad = (clean == 1) & (x[:, 1] > 0.5)
    labels = np.where(bad, 0, clean)
    test_x = rng.normal(size=(2000, 2)).astype(np.float32)
    test_y = (test_x[:, 0] > 0).astype(np.int64)
    space = ActionSpace(kind="discrete", n=2)
    config = TrainConfig(
        learning_rate=1e-2, batch_size=64, max_epochs=100, patience=10, val_fraction=0.3
    )

    def accuracy(weights: np.ndarray | None) -> float:
        r = train_max_likelihood(
            x,
            labels,
            action_space=space,
            arch=Architecture((8,)),
            config=config,
            seed=seed,
            weights=weights,
        )
        h = (test_x - r.input_mean) / r.input_std @ r.layers[0][0].T + r.layers[0][1]
        out = np.maximum(h, 0.01 * h) @ r.layers[1][0].T + r.layers[1][1]  # leaky ReLU
        return float((out.argmax(axis=1) == test_y).mean())

    weighted, unweighted = accuracy(np.where(bad, 0.0, 1.0)), accuracy(None)
    return {"weighted": weighted, "unweighted": unweighted, "gain": weighted - unweighted}


def torque_tracking(pred: np.ndarray, true: np.ndarray) -> dict[str, float]:
    """How well inferred torques track the true ones: the smaller per-dimension correlation,
    and the mean absolute error as a share of that of guessing the mean."""
    corr = [float(np.corrcoef(pred[:, i], true[:, i])[0, 1]) for i in range(true.shape[1])]
    error = np.abs(pred - true).mean()
    guess = np.abs(true - true.mean(axis=0)).mean()
    return {"min_corr": min(corr), "error_over_guess": float(error / guess)}


def bco_alpha_inference_gain(seed: int) -> dict[str, float]:
    """BCO(alpha) on MountainCar from a deliberately short exploration (300 random steps, which
    never leave the valley floor): each iteration adds 300 steps of the imitation policy, which
    drives up the hills where the demonstrator goes, and the inferred demo actions improve. The
    known answer: the refits see states exploration never reached, so accuracy rises."""
    from bco import io
    from bco.settings import (
        BcoAlphaSettings,
        DemosSettings,
        EvaluateSettings,
        InverseModelSettings,
        PolicySettings,
    )
    from bco.stages.bco_alpha import BcoAlphaRun, run_bco_alpha
    from bco.stages.demos import record_demos
    from bco.stages.explore import ExploreSettings, explore
    from bco.stages.inverse_model import fit_inverse_model

    from .conftest import REPO

    expert = io.read_model(REPO / "data/experts/mountaincar/policy.safetensors")
    demos, true = record_demos(
        expert, DemosSettings(episodes=5, seed=100 + seed, max_transitions=200)
    )
    exploration = explore(
        EnvSpec("MountainCar-v0"), ExploreSettings(strategy="fixed", steps=300, seed=seed)
    )
    arch = Architecture((8, 8), "leaky_relu")
    policy = PolicySettings(hidden="8,8", lr=1e-2, batch_size=64, max_epochs=300, patience=20)
    idm, _ = fit_inverse_model(
        exploration, (0, 1), arch=arch, config=TrainConfig.of(policy), seed=seed
    )
    reference = io.read_reference(REPO / "data/experts/mountaincar/expert.json")
    settings = BcoAlphaRun(
        loop=BcoAlphaSettings(
            alpha=1.0, max_iterations=4, patience=100, eval_episodes=1, seed=seed
        ),
        final=EvaluateSettings(),
        policy=policy,
        inverse_model=InverseModelSettings(lr=1e-2, batch_size=64),
    )
    result = run_bco_alpha(
        exploration,
        idm,
        demos,
        reference=reference,
        settings=settings,
        model_hash=io.model_sha256,
    )
    accuracy = [float(np.mean(a.actions == true.actions)) for a in result.inferred]
    return {"first": accuracy[0], "last": accuracy[-1], "gain": accuracy[-1] - accuracy[0]}
