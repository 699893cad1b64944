"""Stage `infer-demo-actions`: the inverse model's most likely action for every demo transition.

Its output is the audit file: per transition the inferred action, the model's probabilities
(discrete) or standard deviation (continuous), a confidence, the BCO iteration and the model hash.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bco.errors import BcoError
from bco.models import (
    INPUT_TRANSITION,
    PRIOR_DEMOS,
    ROLE_INVERSE_MODEL,
    Model,
    check_model_fits,
    softmax,
)
from bco.types import Demos, InferredActions

# Continuous confidence: probability that the true action lies within this fraction of the
# action range around the inferred mean, under the model's Gaussian.
CONFIDENCE_BAND = 0.05

# Expectation-maximisation of a demo prior stops when no parameter moves by more than this.
PRIOR_TOLERANCE = 1e-9
PRIOR_MAX_ITERATIONS = 10_000
TAIL_DEGREES = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
"""The degrees of freedom of the Student-t errors `fit_demo_prior` tries, heaviest tails
first; 64 is all but Gaussian."""


@dataclass(frozen=True)
class DemoPrior:
    """Demo labels under an action prior fitted to the demos (`fit_demo_prior`)."""

    probs: np.ndarray
    """Each transition's posterior over the actions, under the fitted prior."""
    prior: np.ndarray
    """The demonstrator's action frequencies, as fitted."""
    error_scale: float
    """The scale of the model's errors on the demos, in units of its own standard deviations."""
    degrees_of_freedom: float
    """The tails of those errors (Student-t), the likeliest of TAIL_DEGREES."""
    log_likelihood: float
    """Of the demo transitions' changes, in the model's normalised units."""
    iterations: int

    def record(self) -> dict[str, Any]:
        """The fit, for the audit file's metadata."""
        return {
            "actions": [round(float(p), 6) for p in self.prior],
            "error_scale": round(self.error_scale, 6),
            "degrees_of_freedom": self.degrees_of_freedom,
            "iterations": self.iterations,
        }


def infer_demo_actions(
    demos: Demos,
    model: Model,
    *,
    model_sha256: str,
    iteration: int = 0,
    demos_name: str = "demos",
) -> InferredActions:
    """Label each (s_t, s_t+1) pair of the demos with argmax / mean of the inverse model.

    `model_sha256` identifies the model in the audit file; `demos_name` names the demos in
    a refusal."""
    if model.role != ROLE_INVERSE_MODEL or model.input_kind != INPUT_TRANSITION:
        raise BcoError(f"expected an inverse model, got a {model.role}")
    check_model_fits(model, demos.env, demos_name, "inverse model")
    rows_t, rows_t1 = demos.transition_rows()
    obs, next_obs = demos.obs[rows_t], demos.obs[rows_t1]
    space = model.action_space
    features = model.features(obs, next_obs)
    probs = std = None
    meta: dict[str, Any] = {}
    if model.architecture.prior == PRIOR_DEMOS:
        fitted = fit_demo_prior(model.forward(features), len(model.input_indices))
        probs = fitted.probs.astype(np.float32)
        actions = probs.argmax(axis=1)
        confidence = probs.max(axis=1)
        meta["prior"] = fitted.record()
    elif model.others:
        probs, actions, std, confidence = _ensemble_labels(model, features)
    elif space.is_discrete:
        probs = softmax(model.forward(features)).astype(np.float32)
        actions = probs.argmax(axis=1)
        confidence = probs.max(axis=1)
    elif model.std_from_input:
        mean, std = model.forward_with_std(features)
        actions, confidence = _gaussian_confidence(mean, std, space.low, space.high)
    else:
        assert model.log_std is not None
        out = model.forward(features)
        low, high = np.asarray(space.low), np.asarray(space.high)
        actions = np.clip(out, low, high).astype(np.float32)  # the Gaussian mean, as Model.act
        sd = np.exp(model.log_std).astype(np.float32)
        std = np.broadcast_to(sd, actions.shape).copy()
        band = CONFIDENCE_BAND * (high - low)
        per_dim = np.array(
            [math.erf(b / (s * math.sqrt(2))) for b, s in zip(band, sd, strict=True)]
        )
        # The std is input-independent (the paper's model), so what varies per row is whether the
        # mean fell outside the action bounds and had to be clipped: that counts as no confidence.
        inside = (out >= low) & (out <= high)
        confidence = (inside * per_dim).mean(axis=1)
    return InferredActions(
        env=demos.env,
        episode_index=demos.episode_index[rows_t],
        frame_index=demos.frame_index[rows_t],
        obs=obs,
        next_obs=next_obs,
        actions=actions,
        probs=probs,
        std=std,
        confidence=np.asarray(confidence, np.float32),
        bco_iteration=iteration,
        model_sha256=model_sha256,
        meta=meta,
    )


def fit_demo_prior(logits: np.ndarray, change_dim: int) -> DemoPrior:
    """The labels of transitions that a forward model's `logits` rate, under the action prior
    and the error distribution that make the transitions most likely, fitted by
    expectation-maximisation with the model held fixed (for a classifier's outputs and the
    prior alone: Saerens, Latinne & Decaestecker, 2002, "Adjusting the outputs of a classifier
    to new a priori probabilities").

    The logits are -q/2, q each action's squared standardised error over `change_dim`
    features. The errors on the demos are taken as Student-t of scale c (in the model's
    standard deviations) with nu degrees of freedom, c fitted with the prior for each nu of
    TAIL_DEGREES and the likeliest kept. Both matter: off the explored states the model's
    errors are larger than its standard deviations, so its likelihoods are sharper than they
    should be and would outweigh any prior; and its errors there are heavy-tailed (few
    transitions far off), so one Gaussian scale set by those few blunts the likelihoods of the
    rest until the prior drifts to one action."""
    q = -2.0 * np.asarray(logits, dtype=np.float64)
    fits = [_fit_student_t(q, change_dim, nu) for nu in TAIL_DEGREES]
    return max(fits, key=lambda f: f.log_likelihood)


def _fit_student_t(q: np.ndarray, dim: int, nu: float) -> DemoPrior:
    """EM for the prior and the scale under Student-t errors of `nu` degrees of freedom; each
    row's latent precision weight (nu + dim) / (nu + q / c^2) is the E-step's, as usual."""
    n, k = q.shape
    prior, scale2 = np.full(k, 1.0 / k), 1.0
    constant = math.lgamma((nu + dim) / 2) - math.lgamma(nu / 2) - dim / 2 * math.log(nu * math.pi)

    def joint() -> np.ndarray:  # log p(change, a) per row and action
        rated = -(nu + dim) / 2 * np.log1p(q / (nu * scale2)) - dim / 2 * math.log(scale2)
        return rated + constant + np.log(np.maximum(prior, np.finfo(np.float64).tiny))

    iterations, moved = 0, math.inf
    while moved >= PRIOR_TOLERANCE and iterations < PRIOR_MAX_ITERATIONS:
        post = softmax(joint())
        weights = (nu + dim) / (nu + q / scale2)
        new_prior = post.mean(axis=0)
        new_scale2 = max(float((post * weights * q).sum()) / (n * dim), 1e-12)
        moved = max(
            float(np.abs(new_prior - prior).max()), abs(math.sqrt(new_scale2) - math.sqrt(scale2))
        )
        prior, scale2 = new_prior, new_scale2
        iterations += 1
    z = joint()
    top = z.max(axis=1)
    log_likelihood = float((top + np.log(np.exp(z - top[:, None]).sum(axis=1))).sum())
    return DemoPrior(
        probs=softmax(z),
        prior=prior,
        error_scale=math.sqrt(scale2),
        degrees_of_freedom=nu,
        log_likelihood=log_likelihood,
        iterations=iterations,
    )


_ERF = np.frompyfunc(math.erf, 1, 1)


def _ensemble_labels(
    model: Model, features: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray | None, np.ndarray]:
    """An ensemble's (probs, actions, std, confidence). Discrete: the members' mean softmax.
    Continuous: the mixture of the members' Gaussians, by its mean and its standard deviation,
    sqrt(mean of the members' variances + variance of their means): where the members
    disagree, the labels are less certain than any member says."""
    members = model.members()
    space = model.action_space
    if space.is_discrete:
        probs = np.mean([softmax(m.forward(features)) for m in members], axis=0)
        probs = probs.astype(np.float32)
        return probs, probs.argmax(axis=1), None, probs.max(axis=1)
    outputs = [m.forward_with_std(features) for m in members]
    means = np.stack([mean for mean, _ in outputs]).astype(np.float64)
    variances = np.stack([sd for _, sd in outputs]).astype(np.float64) ** 2
    mean = means.mean(axis=0)
    std = np.sqrt(variances.mean(axis=0) + means.var(axis=0)).astype(np.float32)
    actions, confidence = _gaussian_confidence(mean.astype(np.float32), std, space.low, space.high)
    return None, actions, std, confidence


def _gaussian_confidence(
    mean: np.ndarray, std: np.ndarray, low: Any, high: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Clipped means, and per row the mean over dimensions of the probability that the true
    action lies within CONFIDENCE_BAND of the range around the mean (0 where it was clipped):
    with an input-dependent std this differs from row to row."""
    low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
    actions = np.clip(mean, low, high).astype(np.float32)
    band = CONFIDENCE_BAND * (high - low)
    per_dim = _ERF(band / (std.astype(np.float64) * math.sqrt(2))).astype(np.float64)
    inside = (mean >= low) & (mean <= high)
    return actions, (inside * per_dim).mean(axis=1)


def changed_share(before: InferredActions, after: InferredActions) -> float:
    """Share of demo transitions whose inferred action changed since the last iteration.

    Continuous actions count as changed when any dimension moved by more than the confidence
    band (5% of the action range), the same tolerance the audit file's confidence uses.
    """
    if after.env.action_space.is_discrete:
        return float(np.mean(before.actions != after.actions))
    space = after.env.action_space
    band = CONFIDENCE_BAND * (np.asarray(space.high) - np.asarray(space.low))
    moved = np.abs(np.asarray(after.actions) - np.asarray(before.actions)) > band
    return float(moved.any(axis=1).mean())
