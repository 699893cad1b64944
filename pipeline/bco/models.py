"""Model definitions shared by the inverse model, the cloned policy and exported experts.

Every model is an MLP over normalised input features with either a softmax head (discrete
actions) or a Gaussian head whose standard deviation is a learned, input-independent parameter
(continuous actions), as in the paper. Acting uses this numpy forward pass, because a torch call
per environment step costs far more than the arithmetic of a small MLP; training lives in
`bco.training`, so commands that only act never import torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bco.envs import ActionSpace, EnvInfo
from bco.errors import BcoError

ACTIVATIONS = ("leaky_relu", "relu", "tanh")

# What a model reads: a state, or an agent-specific transition (s^a_t, s^a_t+1 - s^a_t). The
# difference is an invertible linear re-parametrisation of the pair (s, s'), so the model class is
# the paper's; it only spares the optimiser from recovering a small difference of large inputs.
INPUT_STATE = "state"
INPUT_TRANSITION = "transition"


@dataclass(frozen=True)
class Architecture:
    hidden: tuple[int, ...] = ()  # () is a linear model
    activation: str = "leaky_relu"

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise BcoError(
                f"unknown activation {self.activation!r}; choose one of {sorted(ACTIVATIONS)}"
            )
        if any(h <= 0 for h in self.hidden):
            raise BcoError(f"hidden layer sizes must be positive, got {list(self.hidden)}")

    def describe(self) -> str:
        if not self.hidden:
            return "linear"
        return "x".join(str(h) for h in self.hidden) + f" {self.activation}"


@dataclass
class Model:
    """A trained model: weights as numpy arrays plus everything needed to check and apply it."""

    role: str  # "inverse_model", "policy" or "expert"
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
        return np.asarray(obs, dtype=np.float32)[..., idx]

    def forward(self, features: np.ndarray) -> np.ndarray:
        """Logits (discrete) or Gaussian means (continuous), computed in numpy."""
        x = (np.asarray(features, dtype=np.float32) - self.input_mean) / self.input_std
        if self.input_clip is not None:
            x = np.clip(x, -self.input_clip, self.input_clip)
        act = _NUMPY_ACTIVATIONS[self.architecture.activation]
        for i, (w, b) in enumerate(self.layers):
            x = x @ w.T + b
            if i < len(self.layers) - 1:
                x = act(x)
        return x

    def act(self, features: np.ndarray) -> np.ndarray:
        """The most likely action: argmax of the softmax, or the Gaussian mean clipped to bounds."""
        out = self.forward(features)
        if self.action_space.is_discrete:
            return np.argmax(out, axis=-1)
        low = np.asarray(self.action_space.low, dtype=np.float32)
        high = np.asarray(self.action_space.high, dtype=np.float32)
        return np.clip(out, low, high).astype(np.float32)

    def sample(self, features: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """An action drawn from the model's distribution (for stochastic rollouts)."""
        out = self.forward(features)
        if self.action_space.is_discrete:
            probs = softmax(out)
            u = rng.random((*probs.shape[:-1], 1))
            return np.minimum((np.cumsum(probs, axis=-1) < u).sum(axis=-1), probs.shape[-1] - 1)
        assert self.log_std is not None
        noise = rng.standard_normal(out.shape).astype(np.float32)
        a = out + np.exp(self.log_std) * noise
        low = np.asarray(self.action_space.low, dtype=np.float32)
        high = np.asarray(self.action_space.high, dtype=np.float32)
        return np.clip(a, low, high).astype(np.float32)


def transition_features(obs: np.ndarray, next_obs: np.ndarray, idx: list[int]) -> np.ndarray:
    s = np.asarray(obs, dtype=np.float32)[..., idx]
    s_next = np.asarray(next_obs, dtype=np.float32)[..., idx]
    return np.concatenate([s, s_next - s], axis=-1)


def softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


_NUMPY_ACTIVATIONS = {
    "leaky_relu": lambda x: np.where(x > 0, x, 0.01 * x),
    "relu": lambda x: np.maximum(x, 0),
    "tanh": np.tanh,
}


@dataclass(frozen=True)
class TrainConfig:
    """Maximum-likelihood training with Adam and early stopping on a held-out split."""

    learning_rate: float = 1e-3
    batch_size: int = 64
    max_epochs: int = 1000
    patience: int = 20  # epochs without a new best validation loss before stopping
    val_fraction: float = 0.3
    weight_decay: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.val_fraction < 1.0:
            raise BcoError(f"val fraction must be in (0, 1), got {self.val_fraction}")
        if self.batch_size <= 0 or self.max_epochs <= 0 or self.patience <= 0:
            raise BcoError("batch size, max epochs and patience must be positive")
        if self.learning_rate <= 0:
            raise BcoError(f"learning rate must be positive, got {self.learning_rate}")
