"""Maximum-likelihood training of bco models with torch: Adam, early stopping, best weights."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from bco import activations, seeds
from bco.envs import ActionSpace, EnvInfo
from bco.errors import BcoError
from bco.models import (
    FORM_FORWARD,
    LOG_STD_MAX,
    LOG_STD_MIN,
    LR_CONSTANT,
    STD_INPUT,
    Architecture,
    Model,
    TrainConfig,
)
from bco.optim import Adam, CosineAnnealing
from bco.types import EpochFn

# Adam without weight decay, as the paper; recorded in every model's training settings.
ADAM_WEIGHT_DECAY = 0.0


@dataclass
class TrainResult:
    layers: list[tuple[np.ndarray, np.ndarray]]
    log_std: np.ndarray | None
    input_mean: np.ndarray
    input_std: np.ndarray
    metrics: dict[str, Any]


class _TorchMlp(nn.Module):
    """A bco model's network and likelihood; `change_dim` > 0: a forward model of the last inputs
    (s' - s) given the first (s), whose outputs are the Bayes inverse's logits (bco.models)."""

    def __init__(
        self, in_dim: int, out_dim: int, arch: Architecture, gaussian: bool, change_dim: int = 0
    ) -> None:
        super().__init__()
        self.std_from_input = gaussian and arch.std_head == STD_INPUT
        self.out_dim = out_dim
        self.change_dim = change_dim
        if change_dim:
            sizes = [in_dim - change_dim, *arch.hidden, out_dim * change_dim]
        else:
            sizes = [in_dim, *arch.hidden, out_dim * (2 if self.std_from_input else 1)]
        mods: list[nn.Module] = []
        for i in range(len(sizes) - 1):
            mods.append(nn.Linear(sizes[i], sizes[i + 1]))
            if i < len(sizes) - 2:
                mods.append(activations.torch_module(arch.activation)())
        self.net = nn.Sequential(*mods)
        fixed = gaussian and not self.std_from_input
        std_dim = change_dim or (out_dim if fixed else 0)
        self.log_std = nn.Parameter(torch.zeros(std_dim)) if std_dim else None
        self.gaussian = gaussian

    def linears(self) -> list[nn.Linear]:
        return [m for m in self.net if isinstance(m, nn.Linear)]

    def outputs(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (discrete) or Gaussian means and log stds (continuous) for inputs `x`."""
        if not self.change_dim:
            return self.net(x)
        assert self.log_std is not None
        state, change = x[:, : -self.change_dim], x[:, -self.change_dim :]
        means = self.net(state).view(len(x), self.out_dim, self.change_dim)
        z = (change[:, None, :] - means) / torch.exp(self.log_std)
        return -0.5 * (z * z).sum(dim=-1)

    def nll(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Per-sample negative log-likelihood of the targets."""
        return self.nll_of(self.outputs(x), y)

    def nll_of(self, out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """`nll` from `out` = outputs(x); a forward model's is of the change given (s, a)."""
        if self.change_dim:
            assert self.log_std is not None
            constant = self.log_std.sum() + 0.5 * self.change_dim * math.log(2 * math.pi)
            return constant - out.gather(1, y[:, None]).squeeze(1)
        if not self.gaussian:
            return nn.functional.cross_entropy(out, y, reduction="none")
        if self.std_from_input:
            out, log_std = out[:, : self.out_dim], out[:, self.out_dim :]
            log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        else:
            assert self.log_std is not None
            log_std = self.log_std
        var = torch.exp(2 * log_std)
        per_dim = 0.5 * ((y - out) ** 2 / var + 2 * log_std + math.log(2 * math.pi))
        return per_dim.sum(dim=-1)


def train_max_likelihood(
    inputs: np.ndarray,
    targets: np.ndarray,
    *,
    action_space: ActionSpace,
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    progress: EpochFn | None = None,
    init: Model | None = None,
    weights: np.ndarray | None = None,
    normalization: tuple[np.ndarray, np.ndarray] | None = None,
) -> TrainResult:
    """Fit p(target | input) by maximum likelihood; keep the weights of the best validation epoch.

    `weights` (per sample, >= 0) weight each log-likelihood, in training and validation;
    `normalization` (input mean, std) replaces the training split's own (ensemble members share
    member 0's). The split is a seeded permutation whose first val_fraction validates. `init`:
    continue from that model's weights and normalisation (BCO(alpha)'s "improve the model"),
    never ending worse on validation than it started."""
    inputs = np.asarray(inputs, dtype=np.float32)
    train_idx, val_idx = _split(len(inputs), config.val_fraction, seed)
    if init is not None:
        mean, std = init.input_mean, init.input_std
    elif normalization is not None:
        mean, std = normalization
    else:
        mean = inputs[train_idx].mean(axis=0)
        std = inputs[train_idx].std(axis=0)
        std = np.where(std < 1e-6, 1.0, std).astype(np.float32)  # constant features pass through
    x = torch.from_numpy((inputs - mean) / std)
    y = _targets(targets, action_space, len(inputs))

    # A forward form explains the second half of its inputs, (s, s' - s), by the first; that it
    # labels discrete actions only is checked where inverse models are fitted (bco.stages).
    change_dim = x.shape[1] // 2 if arch.form == FORM_FORWARD else 0
    torch.manual_seed(seed)
    model = _TorchMlp(
        x.shape[1],
        action_space.dim,
        arch,
        gaussian=not action_space.is_discrete,
        change_dim=change_dim,
    )
    if init is not None:
        _load_weights(model, init)
    x_tr, y_tr = x[train_idx], y[train_idx]
    x_va, y_va = x[val_idx], y[val_idx]
    w = None if weights is None else torch.from_numpy(np.asarray(weights, dtype=np.float32))
    sample_weights = None if w is None else (w[train_idx], w[val_idx])
    epochs, best_epoch, best_loss, val_out = _fit(
        model,
        x_tr,
        y_tr,
        x_va,
        y_va,
        config,
        seed,
        progress,
        start_from_model=init is not None,
        weights=sample_weights,
    )
    final = _final_metrics(model, x_tr, y_tr, val_out, y_va, action_space.is_discrete)
    metrics: dict[str, Any] = {
        "train_samples": len(train_idx),
        "val_samples": len(val_idx),
        "epochs_run": epochs,
        "best_epoch": best_epoch + 1,
        "val_loss": best_loss,
        **final,
    }
    layers = [
        (lin.weight.detach().numpy().copy(), lin.bias.detach().numpy().copy())
        for lin in model.linears()
    ]
    log_std = None if model.log_std is None else model.log_std.detach().numpy().copy()
    if log_std is not None:
        metrics["std"] = [float(s) for s in np.exp(log_std)]
    return TrainResult(layers, log_std, mean.astype(np.float32), std, metrics)


def _split(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(train rows, validation rows): a seeded permutation, its first share validates."""
    n_val = round(n * val_fraction)
    if n < 10 or n_val < 1 or n - n_val < 1:
        raise BcoError(f"too little data to train and validate: {n} samples (need at least 10)")
    perm = np.random.default_rng(seed).permutation(n)
    return perm[n_val:], perm[:n_val]


def _targets(targets: np.ndarray, action_space: ActionSpace, n: int) -> torch.Tensor:
    """Class indices (discrete) or action vectors (continuous), checked against the space."""
    if action_space.is_discrete:
        y = torch.from_numpy(np.asarray(targets, dtype=np.int64))
        if int(y.min()) < 0 or int(y.max()) >= action_space.n:
            raise BcoError(f"actions outside 0..{action_space.n - 1} in the training data")
        return y
    y = torch.from_numpy(np.asarray(targets, dtype=np.float32).reshape(n, -1))
    if y.shape[1] != action_space.dim:
        raise BcoError(f"actions have {y.shape[1]} dims, the action space {action_space.dim}")
    return y


def _fit(
    model: _TorchMlp,
    x_tr: torch.Tensor,
    y_tr: torch.Tensor,
    x_va: torch.Tensor,
    y_va: torch.Tensor,
    config: TrainConfig,
    seed: int,
    progress: EpochFn | None,
    *,
    start_from_model: bool,
    weights: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> tuple[int, int, float, torch.Tensor]:
    """Adam epochs until patience runs out; loads the best weights; (epochs, best, best loss,
    their validation outputs). From a given model, its own loss is the one to beat (best -1)."""
    w_tr, w_va = weights if weights is not None else (None, None)

    def loss_of(x: torch.Tensor, y: torch.Tensor, w: torch.Tensor | None) -> torch.Tensor:
        return reduce(model.nll(x, y), w)

    def reduce(nll: torch.Tensor, w: torch.Tensor | None) -> torch.Tensor:
        return nll.mean() if w is None else (nll * w).sum() / w.sum().clamp_min(1e-12)

    def validation() -> tuple[float, torch.Tensor]:
        with torch.no_grad():
            out = model.outputs(x_va)
            return float(reduce(model.nll_of(out, y_va), w_va)), out

    opt = Adam(list(model.parameters()), lr=config.learning_rate)
    gen = torch.Generator().manual_seed(seed)
    epoch_samples = min(len(x_tr), config.epoch_samples or len(x_tr))
    steps_per_epoch = math.ceil(epoch_samples / config.batch_size)
    schedule = (
        None
        if config.lr_schedule == LR_CONSTANT
        else CosineAnnealing(opt, config.max_epochs * steps_per_epoch)
    )
    best_loss, best_epoch, best_state, best_out = math.inf, -1, None, None
    if start_from_model:
        best_loss, best_out = validation()
        best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
    epoch = 0
    for epoch in range(config.max_epochs):
        model.train()
        order = torch.randperm(len(x_tr), generator=gen)[: config.epoch_samples]
        for start in range(0, len(order), config.batch_size):
            b = order[start : start + config.batch_size]
            loss = loss_of(x_tr[b], y_tr[b], None if w_tr is None else w_tr[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            if schedule is not None:
                schedule.step()
        model.eval()
        val_loss, val_out = validation()
        if not math.isfinite(val_loss):
            raise BcoError(
                "training diverged (non-finite validation loss); lower the learning rate"
            )
        if val_loss < best_loss - 1e-7:
            best_loss, best_epoch, best_out = val_loss, epoch, val_out
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        if progress is not None:
            progress(epoch, val_loss)
        if epoch - best_epoch >= config.patience:
            break
    assert best_state is not None and best_out is not None
    model.load_state_dict(best_state)
    model.eval()
    return epoch + 1, best_epoch, best_loss, best_out


def _final_metrics(
    model: _TorchMlp,
    x_tr: torch.Tensor,
    y_tr: torch.Tensor,
    val_out: torch.Tensor,
    y_va: torch.Tensor,
    discrete: bool,
) -> dict[str, float]:
    """Metrics of the trained model; `val_out`: its validation outputs, kept from the choice."""
    with torch.no_grad():
        out_tr = model.outputs(x_tr)
        metrics = {"train_loss": float(model.nll_of(out_tr, y_tr).mean())}
        if discrete:
            metrics["train_accuracy"] = _accuracy(out_tr, y_tr)
            metrics["val_accuracy"] = _accuracy(val_out, y_va)
        else:
            mean = val_out[:, : model.out_dim]
            metrics["val_rmse"] = float(((mean - y_va) ** 2).mean().sqrt())
            if model.std_from_input:
                log_std = val_out[:, model.out_dim :].clamp(LOG_STD_MIN, LOG_STD_MAX)
                metrics["val_mean_std"] = float(log_std.exp().mean())
    return metrics


def _load_weights(net: _TorchMlp, model: Model) -> None:
    linears = net.linears()
    shapes = [lin.weight.shape for lin in linears]
    if [tuple(w.shape) for w, _ in model.layers] != [tuple(s) for s in shapes]:
        raise BcoError(
            f"cannot continue training a {model.architecture.describe()} model as "
            f"{[tuple(s) for s in shapes]}: the architectures differ"
        )
    with torch.no_grad():
        for lin, (w, b) in zip(linears, model.layers, strict=True):
            lin.weight.copy_(torch.from_numpy(np.asarray(w, np.float32)))
            lin.bias.copy_(torch.from_numpy(np.asarray(b, np.float32)))
        if net.log_std is not None and model.log_std is not None:
            net.log_std.copy_(torch.from_numpy(np.asarray(model.log_std, np.float32)))


def _accuracy(out: torch.Tensor, y: torch.Tensor) -> float:
    return float((out.argmax(dim=-1) == y).float().mean())


def library_versions() -> dict[str, Any]:
    """Versions recorded in model metadata, for provenance."""
    import gymnasium

    from bco import __version__

    return {
        "versions": {
            "bco": __version__,
            "torch": torch.__version__.split("+")[0],
            "numpy": np.__version__,
            "gymnasium": gymnasium.__version__,
        }
    }


def fit_model(
    inputs: np.ndarray,
    targets: np.ndarray,
    *,
    role: str,
    env: EnvInfo,
    input_kind: str,
    input_indices: tuple[int, ...],
    arch: Architecture,
    config: TrainConfig,
    seed: int,
    data_sha256: str = "",
    progress: EpochFn | None = None,
    init: Model | None = None,
    weights: np.ndarray | None = None,
    normalization: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Model, dict[str, Any]]:
    """A trained model with its provenance (data hash, settings, versions), and its metrics."""
    result = train_max_likelihood(
        inputs,
        targets,
        action_space=env.action_space,
        arch=arch,
        config=config,
        seed=seed,
        progress=progress,
        init=init,
        weights=weights,
        normalization=normalization,
    )
    model = Model(
        role=role,
        env=env,
        architecture=arch,
        input_kind=input_kind,
        input_indices=tuple(input_indices),
        input_mean=result.input_mean,
        input_std=result.input_std,
        layers=result.layers,
        log_std=result.log_std,
        info={
            "training_data_sha256": data_sha256,
            "training": _recorded(config),
            "metrics": result.metrics,
            **library_versions(),
        },
    )
    return model, {**result.metrics, "architecture": arch.describe(), "seed": seed}


def fit_members(
    inputs: np.ndarray,
    targets: np.ndarray,
    *,
    arch: Architecture,
    seed: int,
    init: Model | None = None,
    **common: Any,
) -> tuple[Model, dict[str, Any]]:
    """`fit_model` for `arch.ensemble` members fitted alike, member k from its own seed
    (seeds.ensemble_member_seed: member 0 is the single model), each continuing its member of
    `init`: one model holding them, and member 0's metrics with every member's validation loss.
    Members share member 0's input normalisation: the ensemble stores one, and a member trained
    on its own split's would act on inputs shifted from those it learnt."""
    if init is not None and init.architecture.ensemble != arch.ensemble:
        raise BcoError(
            f"cannot continue an ensemble of {init.architecture.ensemble} as one of {arch.ensemble}"
        )
    starts = init.members() if init is not None else [None] * arch.ensemble
    fitted: list[tuple[Model, dict[str, Any]]] = []
    for k, start in enumerate(starts):
        shared = None if not fitted else (fitted[0][0].input_mean, fitted[0][0].input_std)
        member = fit_model(
            inputs,
            targets,
            arch=arch.member,
            seed=seeds.ensemble_member_seed(seed, k),
            init=start,
            normalization=shared,
            **common,
        )
        fitted.append(member)
    model, metrics = fitted[0]
    if arch.ensemble == 1:
        return model, metrics
    losses = [float(m["val_loss"]) for _, m in fitted]
    model = Model.ensemble_of([m for m, _ in fitted])
    model.info["metrics"]["members_val_loss"] = losses
    described = {"architecture": arch.describe(), "ensemble": arch.ensemble}
    return model, {**metrics, **described, "members_val_loss": losses}


def _recorded(config: TrainConfig) -> dict[str, Any]:
    """A model header's training settings, without the defaults older models lack (their bytes)."""
    settings = {**asdict(config), "weight_decay": ADAM_WEIGHT_DECAY}
    if settings["epoch_samples"] is None:
        del settings["epoch_samples"]
    if settings["lr_schedule"] == LR_CONSTANT:
        del settings["lr_schedule"]
    return settings
