"""Baselines that learn a reward from the demos and optimise it with TRPO: GAIL, GAIfO and FEM.

One training loop, written once on stable-baselines3 / sb3-contrib (the `imitation` library
pins gymnasium 0.29 and cannot share an environment with gymnasium 1.4). The three methods
differ only in their reward class:

- GAIL (Ho and Ermon 2016): a neural discriminator on (s, a); needs the true demo actions.
- GAIfO (Torabi, Warnell and Stone 2018): a neural discriminator on (s, s'); state-only, like BCO.
- FEM (Ho, Gupta and Ermon 2016): a linear reward w . phi(s, a) on fixed features, w the unit
  vector from the policy's feature expectations towards the demonstrator's.

The generator is TRPO with the domain's rl-zoo3 block (the experts' settings: the paper used
TRPO for GAIL and FEM). Every environment step of the generator is a post-demonstration
interaction; the learning curve evaluates the current policy every `eval_every` steps on separate
episodes, counted apart as evaluation interactions, so Figure 3 can be drawn from it.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from bco.artifacts import DemoActions, Demos
from bco.baselines import true_action_pairs
from bco.envs import EnvInfo
from bco.errors import BcoError
from bco.expert import ExpertReference, build_trpo, export_policy
from bco.models import Model
from bco.rollout import run_episodes

METHODS = ("gail", "gaifo", "fem")
NEEDS_ACTIONS = {"gail": True, "gaifo": False, "fem": True}
# Normalised observations are clipped here before any reward model sees them: states far from
# the demonstrator's would otherwise produce unbounded inputs.
_CLIP = 10.0


@dataclass(frozen=True)
class AdversarialSettings:
    """What one run of GAIL, GAIfO or FEM does; the generator's settings come separately."""

    method: str
    timesteps: int
    eval_every: int
    eval_episodes: int
    seed: int = 0
    disc_hidden: tuple[int, ...] = (100, 100)
    disc_lr: float = 3e-4
    disc_epochs: int = 1  # passes over each rollout
    disc_batch_size: int = 256
    fem_decay: float = 0.9  # weight of the past in the policy's running feature expectations
    # Where an episode can end early, a reward's sign decides whether ending is attractive:
    # "positive" (GAIL's -log(1 - D)) pays for surviving, right where termination is failure
    # (CartPole, Ant falling); "negative" (log D) pays for ending, right where termination is
    # the goal (MountainCar). Fixed-length tasks (Reacher) do not care.
    reward_sign: str = "positive"
    # Observation indices the reward model sees (None: all). Features the discriminator can
    # separate on without them mattering for the task (Ant's contact forces) can be left out.
    reward_features: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise BcoError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        if self.timesteps <= 0 or self.eval_every <= 0 or self.eval_episodes <= 0:
            raise BcoError("--timesteps, --eval-every and --eval-episodes must be positive")
        if self.reward_sign not in ("positive", "negative"):
            raise BcoError(f"--reward-sign must be positive or negative, got {self.reward_sign!r}")
        if not 0.0 <= self.fem_decay < 1.0:
            raise BcoError(f"--fem-decay must be in [0, 1), got {self.fem_decay}")


@dataclass
class Transitions3:
    """(s, a, s') batches as the reward models see them, observations unnormalised."""

    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray

    def __len__(self) -> int:
        return len(self.obs)


class RewardModel(Protocol):
    """The only part that differs between GAIL, GAIfO and FEM."""

    def update(self, expert: Transitions3, agent: Transitions3) -> dict[str, float]: ...

    def reward(self, batch: Transitions3) -> np.ndarray: ...


class _Inputs:
    """Builds a reward model's input rows: normalised (clipped) states, one-hot discrete actions.

    The normalisation is fixed from the demonstrator's states, so the reward does not drift
    with the agent's own visitation."""

    def __init__(
        self, info: EnvInfo, expert: Transitions3, use: str, indices: tuple[int, ...] | None = None
    ) -> None:
        self.info, self.use = info, use
        self.idx = list(indices) if indices is not None else list(range(info.obs_dim))
        self.mean = expert.obs[:, self.idx].mean(axis=0)
        self.std = np.maximum(expert.obs[:, self.idx].std(axis=0), 1e-3)

    def state(self, obs: np.ndarray) -> np.ndarray:
        return np.clip((obs[:, self.idx] - self.mean) / self.std, -_CLIP, _CLIP)

    def action(self, actions: np.ndarray) -> np.ndarray:
        space = self.info.action_space
        if space.is_discrete:
            return np.eye(space.n, dtype=np.float64)[np.asarray(actions, dtype=np.int64).ravel()]
        return np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)

    def rows(self, b: Transitions3) -> np.ndarray:
        if self.use == "state_action":
            return np.concatenate([self.state(b.obs), self.action(b.actions)], axis=1)
        return np.concatenate([self.state(b.obs), self.state(b.next_obs)], axis=1)


class Discriminator:
    """GAIL / GAIfO: a tanh MLP classifying demonstrator (1) against policy (0) inputs.

    With D the probability of "demonstrator", the reward is GAIL's -log(1 - D) (positive) or
    log D (negative); both are larger for inputs that look like the demonstrator's."""

    def __init__(
        self,
        inputs: _Inputs,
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

    def update(self, expert: Transitions3, agent: Transitions3) -> dict[str, float]:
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

    def reward(self, batch: Transitions3) -> np.ndarray:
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
        self, inputs: _Inputs, expert: Transitions3, decay: float, positive: bool = True
    ) -> None:
        self.inputs, self.decay, self.positive = inputs, decay, positive
        expert_phi = self.features(expert)
        self.mu_expert = expert_phi.mean(axis=0)
        self.mu_agent: np.ndarray | None = None
        self.w = np.zeros_like(self.mu_expert)
        self._expert_phi = expert_phi
        self.shift = 0.0

    def features(self, b: Transitions3) -> np.ndarray:
        x = self.inputs.rows(b)
        return np.concatenate([x, x * x / _CLIP], axis=1)

    def update(self, expert: Transitions3, agent: Transitions3) -> dict[str, float]:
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

    def reward(self, batch: Transitions3) -> np.ndarray:
        return self.features(batch) @ self.w + self.shift


def _empty(info: EnvInfo, n: int) -> Transitions3:
    a_shape = (n,) if info.action_space.is_discrete else (n, info.action_space.dim)
    return Transitions3(np.zeros((n, info.obs_dim)), np.zeros(a_shape), np.zeros((n, info.obs_dim)))


def expert_transitions(method: str, demos: Demos, true: DemoActions | None) -> Transitions3:
    """The demonstrator's side: (s, a) with true actions for GAIL and FEM, (s, s') for GAIfO."""
    rows_t, rows_t1 = demos.transition_rows()
    if len(rows_t) == 0:
        raise BcoError("the demos hold no consecutive frames: nothing to imitate")
    obs, next_obs = demos.obs[rows_t], demos.obs[rows_t1]
    if NEEDS_ACTIONS[method]:
        if true is None:
            raise BcoError(f"{method} needs the demonstrator's true actions (--true-actions)")
        _, actions = true_action_pairs(demos, true)  # matched on the same transition rows
    else:
        a_shape = (len(obs),) if demos.env.action_space.is_discrete else (len(obs), 0)
        actions = np.zeros(a_shape)
    return Transitions3(obs.astype(np.float64), actions, next_obs.astype(np.float64))


def make_reward_model(s: AdversarialSettings, info: EnvInfo, expert: Transitions3) -> RewardModel:
    use = "state_action" if NEEDS_ACTIONS[s.method] else "state_transition"
    inputs = _Inputs(info, expert, use, s.reward_features)
    positive = s.reward_sign == "positive"
    if s.method == "fem":
        return LinearFeatureReward(inputs, expert, s.fem_decay, positive)
    return Discriminator(
        inputs, s.disc_hidden, s.disc_lr, s.disc_epochs, s.disc_batch_size, s.seed, positive
    )


def _reward_wrapper(reward_model: RewardModel, record: list[Transitions3]) -> Any:
    """A VecEnv wrapper that replaces the environment's reward with the learned one.

    It sits below VecNormalize, so it sees raw observations; at episode ends it uses the
    terminal observation SB3 keeps in `info`, not the next episode's first one."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class LearnedReward(VecEnvWrapper):
        def reset(self) -> np.ndarray:
            self._last = self.venv.reset()
            return self._last

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.array(actions)
            self.venv.step_async(actions)

        def step_wait(self) -> Any:
            obs, env_reward, dones, infos = self.venv.step_wait()
            next_obs = np.array(obs, dtype=np.float64)
            for i, done in enumerate(dones):
                if done:
                    next_obs[i] = infos[i]["terminal_observation"]
                infos[i]["env_reward"] = float(env_reward[i])
            batch = Transitions3(np.array(self._last, dtype=np.float64), self._actions, next_obs)
            record.append(batch)
            self._last = obs
            return obs, reward_model.reward(batch).astype(np.float32), dones, infos

    return LearnedReward


def _concat(parts: list[Transitions3]) -> Transitions3:
    return Transitions3(
        np.concatenate([p.obs for p in parts]),
        np.concatenate([p.actions for p in parts]),
        np.concatenate([p.next_obs for p in parts]),
    )


def train_adversarial(
    settings: AdversarialSettings,
    demos: Demos,
    true: DemoActions | None,
    hyperparams: dict[str, Any],
    reference: ExpertReference,
    log: Any = None,
    progress: Any = None,
) -> tuple[Model, dict[str, Any]]:
    """Run GAIL, GAIfO or FEM; return the final policy and metrics with the learning curve.

    `hyperparams` is an rl-zoo3 TRPO block (its n_timesteps is ignored: `settings.timesteps`
    is the budget). The policy returned is the last one, not the best on the noisy curve.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    info = demos.env
    expert = expert_transitions(settings.method, demos, true)
    reward_model = make_reward_model(settings, info, expert)
    record: list[Transitions3] = []
    wrapper = _reward_wrapper(reward_model, record)
    algo, vecnorm = build_trpo(info.spec, hyperparams, settings.seed, wrap=wrapper)
    curve: list[dict[str, Any]] = []
    start = time.perf_counter()
    counted = {"evaluation": 0, "last_eval": -settings.eval_every}
    eval_seed = 2_000_000 + 1000 * settings.seed

    reward_curve: list[dict[str, float]] = []

    def evaluate_now(steps: int, stats: dict[str, float]) -> None:
        model = export_policy(algo, vecnorm, info, role="policy")
        eps = run_episodes(info, model, settings.eval_episodes, eval_seed, deterministic=True)
        returns = np.array([e.total_return for e in eps])
        counted["evaluation"] += int(sum(e.length for e in eps))
        stderr = float(returns.std(ddof=1) / np.sqrt(len(returns))) if len(returns) > 1 else 0.0
        point = {
            "post_demo_interactions": int(steps),
            "mean_return": float(returns.mean()),
            "stderr_return": stderr,
            "normalized_score": reference.normalize(float(returns.mean())),
            "evaluation_interactions": counted["evaluation"],
            "seconds": round(time.perf_counter() - start, 1),
        }
        curve.append(point)  # the same keys in every point: DVC plots needs uniform rows
        if stats:
            reward_curve.append({"post_demo_interactions": int(steps), **stats})
        if log is not None:
            log(
                f"  {steps:>9d} steps {point['seconds']:7.0f} s  "
                f"score {point['normalized_score']:7.3f}  return {point['mean_return']:9.2f}"
            )

    class Loop(BaseCallback):
        """After each rollout: fit the reward model on it, and evaluate when due."""

        def _on_rollout_end(self) -> None:
            agent = _concat(record)
            record.clear()
            stats = reward_model.update(expert, agent)
            if progress is not None:
                progress(self.num_timesteps)
            if self.num_timesteps - counted["last_eval"] >= settings.eval_every:
                counted["last_eval"] = self.num_timesteps
                evaluate_now(self.num_timesteps, stats)

        def _on_step(self) -> bool:
            return True

    evaluate_now(0, {})
    algo.learn(total_timesteps=settings.timesteps, callback=Loop())
    steps = int(algo.num_timesteps)
    if curve[-1]["post_demo_interactions"] != steps:
        evaluate_now(steps, {})
    model = export_policy(algo, vecnorm, info, role="policy")
    model.info = {"baseline": settings.method}
    metrics: dict[str, Any] = {
        "baseline": settings.method,
        "env_id": info.env_id,
        "settings": {**asdict(settings), "disc_hidden": list(settings.disc_hidden)},
        "generator": "TRPO (sb3-contrib)",
        "generator_hyperparams": hyperparams,
        "uses_true_actions": NEEDS_ACTIONS[settings.method],
        "demo_episodes": demos.n_episodes,
        "demo_transitions": len(expert),
        "pre_demo_interactions": 0,
        "post_demo_interactions": steps,
        "evaluation_interactions": counted["evaluation"],
        "train_seconds": round(time.perf_counter() - start, 1),
        "final_curve_score": curve[-1]["normalized_score"],
        "best_curve_score": max(p["normalized_score"] for p in curve),
        "reward_model_curve": reward_curve,  # discriminator loss/accuracy or FEM feature gap
    }
    return model, {"metrics": metrics, "curve": curve}
