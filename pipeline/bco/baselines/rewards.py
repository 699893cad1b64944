"""The reward models of the adversarial baselines: the only part that differs between them.

- GAIL (Ho and Ermon 2016): a neural discriminator on (s, a); needs the true demo actions.
- GAIfO (Torabi, Warnell and Stone 2018): a neural discriminator on (s, s'); state-only, like BCO.
- FEM (Ho, Gupta and Ermon 2016): a linear reward w . phi(s, a) on fixed features, w the unit
  vector from the policy's feature expectations towards the demonstrator's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from bco.envs import EnvInfo

# Normalised observations are clipped here before any reward model sees them: states far from
# the demonstrator's would otherwise produce unbounded inputs.
INPUT_CLIP = 10.0

STATE_ACTION = "state_action"
STATE_TRANSITION = "state_transition"


@dataclass
class RewardBatch:
    """(s, a, s') batches as the reward models see them, observations unnormalised."""

    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray

    def __len__(self) -> int:
        return len(self.obs)


class RewardModel(Protocol):
    """The only part that differs between GAIL, GAIfO and FEM."""

    def update(self, expert: RewardBatch, agent: RewardBatch) -> dict[str, float]: ...

    def reward(self, batch: RewardBatch) -> np.ndarray: ...


class RewardInputs:
    """Builds a reward model's input rows: normalised (clipped) states, one-hot discrete actions.

    The normalisation is fixed from the demonstrator's states, so the reward does not drift
    with the agent's own visitation."""

    def __init__(
        self, info: EnvInfo, expert: RewardBatch, use: str, indices: tuple[int, ...] | None = None
    ) -> None:
        self.info, self.use = info, use
        self.idx = list(indices) if indices is not None else list(range(info.obs_dim))
        self.mean = expert.obs[:, self.idx].mean(axis=0)
        self.std = np.maximum(expert.obs[:, self.idx].std(axis=0), 1e-3)

    def state(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs[:, self.idx] - self.mean) / self.std, -INPUT_CLIP, INPUT_CLIP)

    def action(self, actions: np.ndarray) -> np.ndarray:
        space = self.info.action_space
        if space.is_discrete:
            return np.eye(space.n, dtype=np.float64)[np.asarray(actions, dtype=np.int64).ravel()]
        return np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)

    def rows(self, b: RewardBatch) -> np.ndarray:
        if self.use == STATE_ACTION:
            return np.concatenate([self.state(b.obs), self.action(b.actions)], axis=1)
        return np.concatenate([self.state(b.obs), self.state(b.next_obs)], axis=1)


class Discriminator:
    """GAIL / GAIfO: a tanh MLP classifying demonstrator (1) against policy (0) inputs.

    With D the probability of "demonstrator", the reward is GAIL's -log(1 - D) (positive) or
    log D (negative); both are larger for inputs that look like the demonstrator's."""

    def __init__(
        self,
        inputs: RewardInputs,
        hidden: tuple[int, ...],
        lr: float,
        epochs: int,
        batch: int,
        seed: int,
        positive: bool = True,
    ) -> None:
        import torch
        from torch import nn

        self.torch, self.inputs, self.epochs, self.batch = torch, inputs, epochs, batch
        self.positive = positive
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        width = inputs.rows(_empty(inputs.info, 1)).shape[1]
        layers: list[nn.Module] = []
        for h in hidden:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=lr)

    def _logits(self, rows: np.ndarray) -> Any:
        return self.net(self.torch.as_tensor(rows, dtype=self.torch.float32)).squeeze(-1)

    def update(self, expert: RewardBatch, agent: RewardBatch) -> dict[str, float]:
        torch = self.torch
        e_rows, a_rows = self.inputs.rows(expert), self.inputs.rows(agent)
        loss_fn = torch.nn.BCEWithLogitsLoss()
        losses, accs = [], []
        for _ in range(self.epochs):
            order = self.rng.permutation(len(a_rows))
            for start in range(0, len(order), self.batch):
                a = a_rows[order[start : start + self.batch]]
                e = e_rows[self.rng.integers(0, len(e_rows), size=len(a))]
                logits = self._logits(np.concatenate([e, a]))
                labels = torch.cat([torch.ones(len(e)), torch.zeros(len(a))])
                loss = loss_fn(logits, labels)
                self.opt.zero_grad()
                loss.backward()
                self.opt.step()
                losses.append(float(loss.detach()))
                accs.append(float(((logits > 0).float() == labels).float().mean()))
        return {"disc_loss": float(np.mean(losses)), "disc_accuracy": float(np.mean(accs))}

    def reward(self, batch: RewardBatch) -> np.ndarray:
        with self.torch.no_grad():
            logits = self._logits(self.inputs.rows(batch))
            softplus = self.torch.nn.functional.softplus
            # -log(1 - sigmoid(x)) = softplus(x) and log sigmoid(x) = -softplus(-x), both stable
            r = softplus(logits) if self.positive else -softplus(-logits)
            return r.numpy().astype(np.float64)


class LinearFeatureReward:
    """FEM: reward w . phi(s, a), phi = (s, a, s^2, a^2) on normalised states.

    w is the unit vector from the policy's feature expectations to the demonstrator's: the best
    response of the cost player over the l2 ball (Ho, Gupta and Ermon 2016, Abbeel and Ng 2004).
    The policy's expectations are a running average over rollouts (`decay`), as the projection
    method mixes past policies. The per-step reward is shifted to be non-negative (or
    non-positive) over the demonstrator's features, with the same meaning as GAIL's reward sign."""

    def __init__(
        self, inputs: RewardInputs, expert: RewardBatch, decay: float, positive: bool = True
    ) -> None:
        self.inputs, self.decay, self.positive = inputs, decay, positive
        expert_phi = self.features(expert)
        self.mu_expert = expert_phi.mean(axis=0)
        self.mu_agent: np.ndarray | None = None
        self.w = np.zeros_like(self.mu_expert)
        self._expert_phi = expert_phi
        self.shift = 0.0

    def features(self, b: RewardBatch) -> np.ndarray:
        x = self.inputs.rows(b)
        return np.concatenate([x, x * x / INPUT_CLIP], axis=1)

    def update(self, expert: RewardBatch, agent: RewardBatch) -> dict[str, float]:
        mu = self.features(agent).mean(axis=0)
        if self.mu_agent is None:
            self.mu_agent = mu
        else:
            self.mu_agent = self.decay * self.mu_agent + (1 - self.decay) * mu
        gap = self.mu_expert - self.mu_agent
        norm = float(np.linalg.norm(gap))
        self.w = gap / norm if norm > 1e-12 else np.zeros_like(gap)
        expert_r = self._expert_phi @ self.w
        self.shift = float(-np.min(expert_r) if self.positive else -np.max(expert_r))
        return {"feature_gap": norm}

    def reward(self, batch: RewardBatch) -> np.ndarray:
        return self.features(batch) @ self.w + self.shift


def _empty(info: EnvInfo, n: int) -> RewardBatch:
    a_shape = (n,) if info.action_space.is_discrete else (n, info.action_space.dim)
    return RewardBatch(np.zeros((n, info.obs_dim)), np.zeros(a_shape), np.zeros((n, info.obs_dim)))
