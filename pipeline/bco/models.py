"""Model definitions shared by the inverse model, the cloned policy and exported experts.

Every model is an MLP over normalised input features with either a softmax head (discrete
actions) or a Gaussian head whose standard deviation is a learned, input-independent parameter
(continuous actions), as in the paper, or (inverse models, `std_head="input"`) a further output
of the network: a per-input standard deviation, which the audit reports as uncertainty. An
inverse model of discrete actions may instead be a forward model (`form="forward"`): the network
maps the state to each action's mean change of it, and its logits are each action's Gaussian
log-likelihood of the change seen (Bayes' rule under a uniform prior over the actions, or with
`prior="demos"` one fitted to the demos it labels, in bco.stages.infer).
Acting uses this numpy forward pass, because a torch call per environment step costs far more
than the arithmetic of a small MLP; training lives in `bco.training`, so commands that only act
never import torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from bco.activations import ACTIVATIONS as ACTIVATION_TABLE
from bco.envs import ActionSpace, EnvInfo
from bco.errors import BcoError
from bco.settings import (
    ENSEMBLE_MAX,
    HIDDEN_MAX,
    ActionPrior,
    Activation,
    InverseForm,
    LrSchedule,
    StdHead,
    TrainSettings,
    choices,
    hidden_sizes,
)

ACTIVATIONS = choices(Activation)
STD_HEADS = choices(StdHead)
LR_SCHEDULES = choices(LrSchedule)
LR_CONSTANT = LR_SCHEDULES[0]
STD_FIXED, STD_INPUT = STD_HEADS
FORMS = choices(InverseForm)
FORM_DIRECT, FORM_FORWARD = FORMS
PRIORS = choices(ActionPrior)
PRIOR_UNIFORM, PRIOR_DEMOS = PRIORS
# An input-dependent log std is kept in this range (nats), in training and in use: a model
# cannot claim certainty (or ignorance) without bound on inputs it saw few of.
LOG_STD_MIN, LOG_STD_MAX = -7.0, 2.0

# What a model reads: a state, or an agent-specific transition (s^a_t, s^a_t+1 - s^a_t). The
# difference is an invertible linear re-parametrisation of the pair (s, s'), so the model class is
# the paper's; it only spares the optimiser from recovering a small difference of large inputs.
INPUT_STATE = "state"
INPUT_TRANSITION = "transition"

ROLE_INVERSE_MODEL = "inverse_model"
ROLE_POLICY = "policy"
ROLE_EXPERT = "expert"
ROLES_THAT_ACT = (ROLE_POLICY, ROLE_EXPERT)  # map states to actions; an inverse model does not


@dataclass(frozen=True)
class Architecture:
    """An MLP's shape: hidden layer sizes and their activation."""

    hidden: tuple[int, ...] = ()
    """Hidden layer sizes; () is a linear model."""
    activation: str = ACTIVATIONS[0]
    """One of ACTIVATIONS."""
    std_head: str = STD_FIXED
    """Continuous actions: 'fixed' (the paper's: one learned std for every input) or 'input'
    (the network also outputs each input's log std: heteroscedastic)."""
    ensemble: int = 1
    """Inverse models: how many networks of this shape, trained alike from other seeds."""
    form: str = FORM_DIRECT
    """Inverse models of discrete actions: 'direct' (the paper's: the network maps the
    transition to action logits) or 'forward' (the network maps the state to each action's mean
    change of it; the logits are each action's Gaussian log-likelihood of the change seen)."""
    prior: str = PRIOR_UNIFORM
    """A forward model's action prior when it labels: 'uniform' (the paper's) or 'demos'
    (fitted to the demos it labels, with its errors' scale: bco.stages.infer)."""

    def __post_init__(self) -> None:
        if self.form not in FORMS:
            raise BcoError(f"unknown inverse-model form {self.form!r}; choose one of {list(FORMS)}")
        if self.prior not in PRIORS:
            raise BcoError(f"unknown action prior {self.prior!r}; choose one of {list(PRIORS)}")
        if not 1 <= self.ensemble <= ENSEMBLE_MAX:
            raise BcoError(f"an ensemble has 1..{ENSEMBLE_MAX} members, got {self.ensemble}")
        if self.std_head not in STD_HEADS:
            raise BcoError(f"unknown std head {self.std_head!r}; choose one of {list(STD_HEADS)}")
        if self.activation not in ACTIVATIONS:
            raise BcoError(
                f"unknown activation {self.activation!r}; choose one of {sorted(ACTIVATIONS)}"
            )
        if any(not 0 < h <= HIDDEN_MAX for h in self.hidden):
            raise BcoError(f"hidden layer sizes must be 1..{HIDDEN_MAX}, got {list(self.hidden)}")

    def describe(self) -> str:
        head = ", input-dependent std" if self.std_head == STD_INPUT else ""
        head += ", forward model" if self.form == FORM_FORWARD else ""
        head += ", prior fitted to the demos" if self.prior == PRIOR_DEMOS else ""
        members = f", ensemble of {self.ensemble}" if self.ensemble > 1 else ""
        if not self.hidden:
            return "linear" + head + members
        return "x".join(str(h) for h in self.hidden) + f" {self.activation}{head}{members}"

    @property
    def member(self) -> Architecture:
        """One member's architecture."""
        return replace(self, ensemble=1)

    @classmethod
    def of(cls, settings: TrainSettings) -> Architecture:
        """The architecture a training section asks for (std_head, ensemble: inverse models)."""
        hidden = hidden_sizes(settings.hidden)
        std_head = getattr(settings, "std_head", STD_FIXED)
        ensemble = getattr(settings, "ensemble", 1)
        form = getattr(settings, "form", FORM_DIRECT)
        prior = getattr(settings, "prior", PRIOR_UNIFORM)
        return cls(hidden, settings.activation, std_head, ensemble, form, prior)


@dataclass
class Model:
    """A trained model: weights as numpy arrays plus everything needed to check and apply it."""

    role: str  # ROLE_INVERSE_MODEL, ROLE_POLICY or ROLE_EXPERT
    env: EnvInfo
    architecture: Architecture
    input_kind: str
    input_indices: tuple[int, ...]
    input_mean: np.ndarray
    input_std: np.ndarray
    layers: list[tuple[np.ndarray, np.ndarray]]  # (weight [out, in], bias [out]) per Linear
    log_std: np.ndarray | None = None  # continuous heads only
    input_clip: float | None = None  # experts trained behind VecNormalize clip their inputs
    info: dict[str, Any] = field(default_factory=dict)  # data hashes, metrics, versions
    # An ensemble's other members: their (layers, log_std), on the same inputs and normalisation.
    others: list[tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray | None]] = field(
        default_factory=list
    )

    def members(self) -> list[Model]:
        """Each member as a model of its own (just this model, outside an ensemble)."""
        if not self.others:
            return [self]
        single = replace(self, architecture=self.architecture.member, others=[])
        return [single] + [replace(single, layers=ls, log_std=sd) for ls, sd in self.others]

    @staticmethod
    def ensemble_of(members: list[Model]) -> Model:
        """One model holding `members` (alike but for their weights) as an ensemble."""
        first = members[0]
        for m in members[1:]:  # one normalisation is stored: every member must have learnt it
            if not (
                np.array_equal(m.input_mean, first.input_mean)
                and np.array_equal(m.input_std, first.input_std)
            ):
                raise ValueError("ensemble members must share one input normalisation")
        arch = replace(first.architecture, ensemble=len(members))
        others = [(m.layers, m.log_std) for m in members[1:]]
        return replace(first, architecture=arch, others=others)

    @property
    def action_space(self) -> ActionSpace:
        return self.env.action_space

    @property
    def input_dim(self) -> int:
        return len(self.input_indices) * (2 if self.input_kind == INPUT_TRANSITION else 1)

    def features(self, obs: np.ndarray, next_obs: np.ndarray | None = None) -> np.ndarray:
        """The model's raw input for states (policies) or transitions (inverse models)."""
        idx = list(self.input_indices)
        if self.input_kind == INPUT_TRANSITION:
            if next_obs is None:
                raise ValueError("an inverse model needs the next state")
            return transition_features(obs, next_obs, idx)
        obs = np.asarray(obs, dtype=np.float32)
        return obs if self._plan.all_inputs else obs[..., idx]

    @cached_property
    def _plan(self) -> _ForwardPlan:
        """Arrays laid out once for the forward pass: acting calls it once per environment step."""
        bounds = self.action_space
        return _ForwardPlan(
            all_inputs=self.input_indices == tuple(range(self.env.obs_dim)),
            layers=[(w.T, b) for w, b in self.layers],
            activation=ACTIVATION_TABLE[self.architecture.activation].numpy,
            low=None if bounds.is_discrete else np.asarray(bounds.low, dtype=np.float32),
            high=None if bounds.is_discrete else np.asarray(bounds.high, dtype=np.float32),
        )

    @property
    def std_from_input(self) -> bool:
        return self.architecture.std_head == STD_INPUT and not self.action_space.is_discrete

    @property
    def is_forward(self) -> bool:
        """Whether this inverse model is a forward model inverted by Bayes' rule."""
        return self.architecture.form == FORM_FORWARD

    @property
    def network_input_dim(self) -> int:
        """Width of the first layer's input: the features, or a forward model's state part."""
        return len(self.input_indices) if self.is_forward else self.input_dim

    @property
    def output_dim(self) -> int:
        """Width of the last layer: logits or means (a forward model's: each action's mean
        change of the state), and the log stds of an 'input' head."""
        if self.is_forward:
            return self.action_space.n * len(self.input_indices)
        return self.action_space.dim * (2 if self.std_from_input else 1)

    @cached_property
    def _members(self) -> list[Model]:
        return self.members()

    def forward(self, features: np.ndarray) -> np.ndarray:
        """Logits (discrete) or Gaussian means (continuous), computed in numpy. An ensemble's are
        its members' mean: of their means, or the log of their mean action probabilities."""
        if self.others:
            outs = [m.forward(features) for m in self._members]
            if self.action_space.is_discrete:
                probs = np.mean([softmax(o) for o in outs], axis=0)
                return np.log(np.maximum(probs, np.finfo(np.float32).tiny))
            return np.mean(outs, axis=0)
        out = self._raw(features)
        return out[..., : self.action_space.dim] if self.std_from_input else out

    def forward_with_std(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gaussian means and standard deviations (continuous actions), one row per input."""
        if self.action_space.is_discrete:
            raise BcoError("a discrete-action model has no standard deviation")
        out = self._raw(features)
        dim = self.action_space.dim
        if self.std_from_input:
            log_std = np.clip(out[..., dim:], LOG_STD_MIN, LOG_STD_MAX)
            return out[..., :dim], np.exp(log_std).astype(np.float32)
        assert self.log_std is not None
        return out, np.broadcast_to(np.exp(self.log_std), out.shape).astype(np.float32)

    def _raw(self, features: np.ndarray) -> np.ndarray:
        plan = self._plan
        x = (np.asarray(features, dtype=np.float32) - self.input_mean) / self.input_std
        if self.input_clip is not None:
            x = np.minimum(np.maximum(x, -self.input_clip), self.input_clip)
        change = None
        if self.is_forward:
            width = len(self.input_indices)
            x, change = x[..., :width], x[..., width:]
        last = len(plan.layers) - 1
        for i, (w_t, b) in enumerate(plan.layers):
            x = x @ w_t + b
            if i < last:
                x = plan.activation(x)
        if change is not None:
            assert self.log_std is not None
            return change_log_likelihoods(x, change, self.log_std)
        return x

    def greedy(self, out: np.ndarray) -> np.ndarray:
        """The most likely action for forward() outputs: argmax, or the mean clipped to bounds."""
        plan = self._plan
        if plan.low is None:
            return np.argmax(out, axis=-1)
        return np.minimum(np.maximum(out, plan.low), plan.high).astype(np.float32, copy=False)

    def draw(self, out: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """An action drawn from the distribution that forward() outputs describe."""
        plan = self._plan
        if plan.low is None:
            probs = softmax(out)
            u = rng.random((*probs.shape[:-1], 1))
            return np.minimum((np.cumsum(probs, axis=-1) < u).sum(axis=-1), probs.shape[-1] - 1)
        if self.log_std is None:
            raise BcoError("sampling actions needs a fixed std head (the policies' own)")
        noise = rng.standard_normal(out.shape).astype(np.float32)
        a = out + np.exp(self.log_std) * noise
        return np.minimum(np.maximum(a, plan.low), plan.high).astype(np.float32, copy=False)

    def act(self, features: np.ndarray) -> np.ndarray:
        """The most likely action: argmax of the softmax, or the Gaussian mean clipped to bounds."""
        return self.greedy(self.forward(features))


@dataclass(frozen=True)
class _ForwardPlan:
    all_inputs: bool
    layers: list[tuple[np.ndarray, np.ndarray]]
    activation: Any
    low: np.ndarray | None  # None for discrete actions
    high: np.ndarray | None


def transition_features(obs: np.ndarray, next_obs: np.ndarray, idx: list[int]) -> np.ndarray:
    """An inverse model's inputs: the agent features `idx` of s_t, and their change to s_t+1."""
    s = np.asarray(obs, dtype=np.float32)[..., idx]
    s_next = np.asarray(next_obs, dtype=np.float32)[..., idx]
    return np.concatenate([s, s_next - s], axis=-1)


def change_log_likelihoods(
    means: np.ndarray, change: np.ndarray, log_std: np.ndarray
) -> np.ndarray:
    """A forward model's logits: each action's Gaussian log-likelihood of the (normalised)
    change, from the actions' means side by side in `means`, without the constant they share."""
    width = change.shape[-1]
    mu = means.reshape(*means.shape[:-1], means.shape[-1] // width, width)
    z = (change[..., None, :] - mu) / np.exp(log_std)
    return -0.5 * (z * z).sum(axis=-1)


def softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


@dataclass(frozen=True)
class TrainConfig:
    """Maximum-likelihood training with Adam and early stopping on a held-out split."""

    learning_rate: float
    batch_size: int
    max_epochs: int
    patience: int
    val_fraction: float
    """The settings' meanings: bco.settings.TrainSettings."""
    lr_schedule: str = LR_CONSTANT
    """constant, or cosine: from learning_rate down to 0 over max_epochs' steps."""
    epoch_samples: int | None = None
    """Train on a fresh random draw of at most this many training samples per epoch
    (None: all of them). BCO(alpha)'s refits use it: M new samples barely move a model fit on
    |I_pre| of them, so a full pass over 500k samples per refit epoch buys nothing."""

    def __post_init__(self) -> None:
        if self.epoch_samples is not None and self.epoch_samples < 1:
            raise BcoError(f"epoch samples must be positive, got {self.epoch_samples}")
        if not 0.0 < self.val_fraction < 1.0:
            raise BcoError(f"val fraction must be in (0, 1), got {self.val_fraction}")
        if self.batch_size <= 0 or self.max_epochs <= 0 or self.patience <= 0:
            raise BcoError("batch size, max epochs and patience must be positive")
        if self.lr_schedule not in LR_SCHEDULES:
            raise BcoError(f"lr schedule must be one of {', '.join(LR_SCHEDULES)}")
        if self.learning_rate <= 0:
            raise BcoError(f"learning rate must be positive, got {self.learning_rate}")

    @classmethod
    def of(cls, settings: TrainSettings, **changes: Any) -> TrainConfig:
        """The training a section asks for, with `changes` (a refit's epochs) laid over it."""
        values = {
            "learning_rate": settings.lr,
            "lr_schedule": settings.lr_schedule,
            "batch_size": settings.batch_size,
            "max_epochs": settings.max_epochs,
            "patience": settings.patience,
            "val_fraction": settings.val_fraction,
        }
        return cls(**{**values, **changes})


def check_model_fits(model: Model, env: EnvInfo, data_name: str, what: str) -> None:
    """Refuse to apply a model to data from another environment, with what differs."""
    diffs = []
    if model.env.env_id != env.env_id:
        diffs.append(f"environment {model.env.env_id} vs {env.env_id}")
    if model.env.env_kwargs != env.env_kwargs:
        diffs.append(f"environment kwargs {model.env.env_kwargs} vs {env.env_kwargs}")
    if model.env.obs_dim != env.obs_dim:
        diffs.append(f"observation size {model.env.obs_dim} vs {env.obs_dim}")
    if model.env.action_space != env.action_space:
        diffs.append(
            f"action space {model.env.action_space.to_dict()} vs {env.action_space.to_dict()}"
        )
    if diffs:
        raise BcoError(f"the {what} does not fit {data_name}: " + "; ".join(diffs))


def same_weights(a: Model | None, b: Model) -> bool:
    """Whether two models (ensembles: every member) hold the same weights and normalisation."""
    if a is None or len(a.others) != len(b.others):
        return False
    return all(_same_member(x, y) for x, y in zip(a.members(), b.members(), strict=True))


def _same_member(a: Model, b: Model) -> bool:
    if len(a.layers) != len(b.layers) or (a.log_std is None) != (b.log_std is None):
        return False
    pairs = [(a.input_mean, b.input_mean), (a.input_std, b.input_std)]
    for (weight_a, bias_a), (weight_b, bias_b) in zip(a.layers, b.layers, strict=True):
        pairs += [(weight_a, weight_b), (bias_a, bias_b)]
    if a.log_std is not None and b.log_std is not None:
        pairs.append((a.log_std, b.log_std))
    return all(np.array_equal(x, y) for x, y in pairs)
