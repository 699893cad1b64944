"""Model definitions shared by the inverse model, the cloned policy and exported experts.

Every model is an MLP over normalised input features with either a softmax head (discrete
actions) or a Gaussian head whose standard deviation is a learned, input-independent parameter
(continuous actions), as in the paper. Training uses torch; acting uses a numpy forward pass,
because a torch call per environment step costs far more than the arithmetic of a small MLP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from bco.envs import ActionSpace, EnvInfo
from bco.errors import BcoError

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "leaky_relu": nn.LeakyReLU,
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
}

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
            u = rng.random(probs.shape[:-1] + (1,))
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


@dataclass
class TrainResult:
    layers: list[tuple[np.ndarray, np.ndarray]]
    log_std: np.ndarray | None
    input_mean: np.ndarray
    input_std: np.ndarray
    metrics: dict[str, Any]


class _TorchMlp(nn.Module):
    def __init__(self, in_dim: int, out_dim: int, arch: Architecture, gaussian: bool) -> None:
        super().__init__()
        sizes = [in_dim, *arch.hidden, out_dim]
        mods: list[nn.Module] = []
        for i in range(len(sizes) - 1):
            mods.append(nn.Linear(sizes[i], sizes[i + 1]))
            if i < len(sizes) - 2:
                mods.append(ACTIVATIONS[arch.activation]())
        self.net = nn.Sequential(*mods)
        self.log_std = nn.Parameter(torch.zeros(out_dim)) if gaussian else None

    def linears(self) -> list[nn.Linear]:
        return [m for m in self.net if isinstance(m, nn.Linear)]

    def nll(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Per-sample negative log-likelihood of the targets."""
        out = self.net(x)
        if self.log_std is None:
            return nn.functional.cross_entropy(out, y, reduction="none")
        var = torch.exp(2 * self.log_std)
        per_dim = 0.5 * ((y - out) ** 2 / var + 2 * self.log_std + math.log(2 * math.pi))
        return per_dim.sum(dim=-1)


def train_max_likelihood(
    inputs: np.ndarray,
    targets: np.ndarray,
    action_space: ActionSpace,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    progress: Any = None,
) -> TrainResult:
    """Fit p(target | input) by maximum likelihood; keep the weights of the best validation epoch.

    The split is a seeded permutation: the first val_fraction of it validates.
    """
    inputs = np.asarray(inputs, dtype=np.float32)
    n = len(inputs)
    n_val = int(round(n * config.val_fraction))
    if n < 10 or n_val < 1 or n - n_val < 1:
        raise BcoError(f"too little data to train and validate: {n} samples (need at least 10)")
    rng = np.random.default_rng(seed)
    perm = rng.permutation(n)
    val_idx, train_idx = perm[:n_val], perm[n_val:]

    mean = inputs[train_idx].mean(axis=0)
    std = inputs[train_idx].std(axis=0)
    std = np.where(std < 1e-6, 1.0, std).astype(np.float32)  # constant features pass through
    x = torch.from_numpy((inputs - mean) / std)
    discrete = action_space.is_discrete
    if discrete:
        y = torch.from_numpy(np.asarray(targets, dtype=np.int64))
        if int(y.min()) < 0 or int(y.max()) >= action_space.n:
            raise BcoError(f"actions outside 0..{action_space.n - 1} in the training data")
    else:
        y = torch.from_numpy(np.asarray(targets, dtype=np.float32).reshape(n, -1))
        if y.shape[1] != action_space.dim:
            raise BcoError(f"actions have {y.shape[1]} dims, the action space {action_space.dim}")

    torch.manual_seed(seed)
    model = _TorchMlp(x.shape[1], action_space.dim, arch, gaussian=not discrete)
    opt = torch.optim.Adam(
        model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    gen = torch.Generator().manual_seed(seed)
    x_tr, y_tr = x[train_idx], y[train_idx]
    x_va, y_va = x[val_idx], y[val_idx]

    best_loss, best_epoch, best_state = math.inf, -1, None
    history: list[float] = []
    epoch = 0
    for epoch in range(config.max_epochs):
        model.train()
        order = torch.randperm(len(x_tr), generator=gen)
        for start in range(0, len(order), config.batch_size):
            b = order[start : start + config.batch_size]
            loss = model.nll(x_tr[b], y_tr[b]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        model.eval()
        with torch.no_grad():
            val_loss = float(model.nll(x_va, y_va).mean())
        if not math.isfinite(val_loss):
            raise BcoError("training diverged (non-finite validation loss); lower the learning rate")
        history.append(val_loss)
        if val_loss < best_loss - 1e-7:
            best_loss, best_epoch = val_loss, epoch
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        if progress is not None:
            progress(epoch, val_loss)
        if epoch - best_epoch >= config.patience:
            break

    assert best_state is not None
    model.load_state_dict(best_state)
    model.eval()
    with torch.no_grad():
        train_loss = float(model.nll(x_tr, y_tr).mean())
        metrics: dict[str, Any] = {
            "train_samples": len(train_idx),
            "val_samples": len(val_idx),
            "epochs_run": epoch + 1,
            "best_epoch": best_epoch + 1,
            "train_loss": train_loss,
            "val_loss": best_loss,
        }
        if discrete:
            metrics["train_accuracy"] = _accuracy(model, x_tr, y_tr)
            metrics["val_accuracy"] = _accuracy(model, x_va, y_va)
        else:
            metrics["val_rmse"] = float(((model.net(x_va) - y_va) ** 2).mean().sqrt())
    layers = [
        (lin.weight.detach().numpy().copy(), lin.bias.detach().numpy().copy())
        for lin in model.linears()
    ]
    log_std = None if model.log_std is None else model.log_std.detach().numpy().copy()
    if log_std is not None:
        metrics["std"] = [float(s) for s in np.exp(log_std)]
    return TrainResult(layers, log_std, mean.astype(np.float32), std, metrics)


def _accuracy(model: _TorchMlp, x: torch.Tensor, y: torch.Tensor) -> float:
    return float((model.net(x).argmax(dim=-1) == y).float().mean())
