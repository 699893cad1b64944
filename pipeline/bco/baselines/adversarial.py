"""Baselines that learn a reward from the demos and optimise it with TRPO: GAIL, GAIfO and FEM.

One training loop, written once on stable-baselines3 / sb3-contrib (the `imitation` library
pins gymnasium 0.29 and cannot share an environment with gymnasium 1.4). The three methods
differ only in their reward class (`bco.baselines.rewards`).

The generator is TRPO with the domain's rl-zoo3 block (the experts' settings: the paper used
TRPO for GAIL and FEM). Every environment step of the generator is a post-demonstration
interaction; the learning curve evaluates the current policy every `eval_every` steps on separate
episodes, counted apart as evaluation interactions, so Figure 3 can be drawn from it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from bco import methods, seeds
from bco.baselines.bc import true_action_pairs
from bco.baselines.generator import fisher_trpo
from bco.baselines.rewards import (
    STATE_ACTION,
    STATE_TRANSITION,
    Discriminator,
    LinearFeatureReward,
    RewardBatch,
    RewardInputs,
    RewardModel,
)
from bco.envs import EnvInfo, parse_indices
from bco.errors import BcoError
from bco.experts import build_trpo, export_policy
from bco.models import ROLE_POLICY, Model
from bco.rollout import run_episodes
from bco.settings import AdversarialSettings, hidden_sizes
from bco.stages.evaluate import stderr
from bco.types import DemoActions, Demos, ExpertReference, LogFn

METHODS = tuple(methods.ADVERSARIAL)
NEEDS_ACTIONS = {name: m.uses_true_actions for name, m in methods.ADVERSARIAL.items()}


@dataclass(frozen=True)
class AdversarialRun:
    """One run of GAIL, GAIfO or FEM as the loop reads it: the method and its resolved settings
    (their meanings: bco.settings.AdversarialSettings); the generator's come separately."""

    method: str
    timesteps: int
    eval_every: int
    eval_episodes: int
    seed: int
    disc_hidden: tuple[int, ...]
    disc_lr: float
    disc_epochs: int
    disc_batch_size: int
    fem_decay: float
    reward_sign: str
    reward_features: tuple[int, ...] | None
    # Where an episode can end early, a reward's sign decides whether ending is attractive:
    # "positive" (GAIL's -log(1 - D)) pays for surviving, right where termination is failure
    # (CartPole, Ant falling); "negative" (log D) pays for ending, right where termination is
    # the goal (MountainCar). Fixed-length tasks (Reacher) do not care. Features the
    # discriminator can separate on without them mattering for the task (Ant's contact forces)
    # can be left out of `reward_features`.

    @classmethod
    def of(cls, method: str, s: AdversarialSettings, obs_dim: int) -> AdversarialRun:
        """The run `method` makes with settings `s` in an environment of `obs_dim` features."""
        if method not in METHODS:
            raise BcoError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
        features = None if s.reward_features == "all" else parse_indices(s.reward_features, obs_dim)
        return cls(
            method=method,
            timesteps=s.timesteps,
            eval_every=s.eval_every,
            eval_episodes=s.eval_episodes,
            seed=s.seed,
            disc_hidden=hidden_sizes(s.disc_hidden),
            disc_lr=s.disc_lr,
            disc_epochs=s.disc_epochs,
            disc_batch_size=DISC_BATCH_SIZE,
            fem_decay=s.fem_decay,
            reward_sign=s.reward_sign,
            reward_features=features,
        )


DISC_BATCH_SIZE = 256
"""Discriminator minibatch size."""


def expert_transitions(method: str, demos: Demos, true: DemoActions | None) -> RewardBatch:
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
    return RewardBatch(obs.astype(np.float64), actions, next_obs.astype(np.float64))


def make_reward_model(s: AdversarialRun, info: EnvInfo, expert: RewardBatch) -> RewardModel:
    use = STATE_ACTION if NEEDS_ACTIONS[s.method] else STATE_TRANSITION
    inputs = RewardInputs(info, expert, use, s.reward_features)
    positive = s.reward_sign == "positive"
    if s.method == "fem":
        return LinearFeatureReward(inputs, expert, s.fem_decay, positive)
    return Discriminator(
        inputs, s.disc_hidden, s.disc_lr, s.disc_epochs, s.disc_batch_size, s.seed, positive
    )


def _recording_wrapper(record: list[RewardBatch], dones: list[np.ndarray]) -> Any:
    """A VecEnv wrapper that records every transition and hands TRPO a zero reward; the learned
    reward is put in at the end of the rollout, for all of it in one call (`_Relabel`).

    It sits below VecNormalize, so it sees raw observations; at episode ends it uses the
    terminal observation SB3 keeps in `info`, not the next episode's first one."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class RecordTransitions(VecEnvWrapper):
        def reset(self) -> np.ndarray:
            self._last = self.venv.reset()
            return self._last

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.array(actions)
            self.venv.step_async(actions)

        def step_wait(self) -> Any:
            obs, env_reward, done, infos = self.venv.step_wait()
            next_obs = np.array(obs, dtype=np.float64)
            for i, ended in enumerate(done):
                if ended:
                    next_obs[i] = infos[i]["terminal_observation"]
                infos[i]["env_reward"] = float(env_reward[i])
            record.append(
                RewardBatch(np.array(self._last, dtype=np.float64), self._actions, next_obs)
            )
            dones.append(np.array(done, dtype=bool))
            self._last = obs
            return obs, np.zeros(len(done), dtype=np.float32), done, infos

    return RecordTransitions


class _Relabel:
    """Writes the learned reward of a whole rollout into TRPO's buffer in one batched call and
    recomputes its returns and advantages: the reward model only changes between rollouts, so
    this is the reward a per-step call would give, at one torch call per rollout instead of one
    per environment step. Reward normalisation is VecNormalize's own (a running variance of the
    discounted return, clipped), done here over the rollout in step order, because VecNormalize
    would only see the zeros the environment hands TRPO."""

    def __init__(self, reward_model: RewardModel, vecnorm: Any) -> None:
        from stable_baselines3.common.running_mean_std import RunningMeanStd

        self.reward_model, self.vecnorm = reward_model, vecnorm
        if vecnorm is not None:
            vecnorm.norm_reward = False  # its statistics would be of zeros; ours replace them
            self.ret_rms = RunningMeanStd(shape=())
            self.returns = np.zeros(vecnorm.num_envs)

    def __call__(self, agent: RewardBatch, dones: np.ndarray, algo: Any, locals_: dict) -> None:
        buffer = algo.rollout_buffer
        # float32, as an environment hands rewards to VecNormalize and TRPO
        rewards = self.reward_model.reward(agent).astype(np.float32).reshape(buffer.rewards.shape)
        if self.vecnorm is not None:
            rewards = self._normalized(rewards, dones)
        # The buffer holds only SB3's bootstrap of truncated episodes (gamma * V(terminal)).
        buffer.rewards += rewards
        buffer.compute_returns_and_advantage(last_values=locals_["values"], dones=locals_["dones"])

    def _normalized(self, rewards: np.ndarray, dones: np.ndarray) -> np.ndarray:
        v = self.vecnorm
        out = np.empty_like(rewards)
        for t in range(len(rewards)):  # VecNormalize.step_wait, step by step
            self.returns = self.returns * v.gamma + rewards[t]
            self.ret_rms.update(self.returns)
            scale = np.sqrt(self.ret_rms.var + v.epsilon)
            out[t] = np.clip(rewards[t] / scale, -v.clip_reward, v.clip_reward)
            self.returns[dones[t]] = 0
        return out


def _concat(parts: list[RewardBatch]) -> RewardBatch:
    return RewardBatch(
        np.concatenate([p.obs for p in parts]),
        np.concatenate([p.actions for p in parts]),
        np.concatenate([p.next_obs for p in parts]),
    )


@dataclass
class AdversarialResult:
    """A finished GAIL, GAIfO or FEM run: its metrics file and its learning curve."""

    metrics: dict[str, Any]
    """Interaction counts, settings, curve summary and the reward model's own curve."""
    curve: list[dict[str, Any]]
    """Score against post-demo interactions, one point every `eval_every` steps."""


@dataclass
class _LearningCurve:
    """Scores the current generator on separate episodes, counted as evaluation interactions."""

    algo: Any
    vecnorm: Any
    info: EnvInfo
    settings: AdversarialRun
    reference: ExpertReference
    log: LogFn | None
    start: float = field(default_factory=time.perf_counter)
    points: list[dict[str, Any]] = field(default_factory=list)
    reward_points: list[dict[str, float]] = field(default_factory=list)
    evaluation_interactions: int = 0
    last_due: int | None = None  # the rollout end that last made a point due

    def after_rollout(self, steps: int, stats: dict[str, float]) -> None:
        """A point when `eval_every` steps have passed since the last due one (the first
        rollout's end is always due)."""
        if self.last_due is None or steps - self.last_due >= self.settings.eval_every:
            self.last_due = steps
            self.add(steps, stats)

    def policy(self) -> Model:
        return export_policy(self.algo, self.vecnorm, self.info, role=ROLE_POLICY)

    def add(self, steps: int, stats: dict[str, float]) -> None:
        s = self.settings
        eps = run_episodes(
            self.info,
            self.policy(),
            s.eval_episodes,
            seeds.adversarial_evaluation_seed(s.seed),
            deterministic=True,
        )
        returns = np.array([e.total_return for e in eps])
        self.evaluation_interactions += int(sum(e.length for e in eps))
        point = {
            "post_demo_interactions": int(steps),
            "mean_return": float(returns.mean()),
            "stderr_return": stderr(returns),
            "normalized_score": self.reference.normalize(float(returns.mean())),
            "evaluation_interactions": self.evaluation_interactions,
            "seconds": round(time.perf_counter() - self.start, 1),
        }
        self.points.append(point)  # the same keys in every point: DVC plots needs uniform rows
        if stats:
            self.reward_points.append({"post_demo_interactions": int(steps), **stats})
        if self.log is not None:
            self.log(
                f"  {steps:>9d} steps {point['seconds']:7.0f} s  "
                f"score {point['normalized_score']:7.3f}  return {point['mean_return']:9.2f}"
            )


def train_adversarial(
    settings: AdversarialRun,
    demos: Demos,
    true: DemoActions | None,
    *,
    hyperparams: dict[str, Any],
    reference: ExpertReference,
    log: LogFn | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[Model, AdversarialResult]:
    """Run GAIL, GAIfO or FEM; return the final policy and metrics with the learning curve.

    `hyperparams` is an rl-zoo3 TRPO block (its n_timesteps is ignored: `settings.timesteps`
    is the budget). The policy returned is the last one, not the best on the noisy curve.
    `progress` receives the number of generator steps done so far.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    info = demos.env
    expert = expert_transitions(settings.method, demos, true)
    reward_model = make_reward_model(settings, info, expert)
    record: list[RewardBatch] = []
    dones: list[np.ndarray] = []
    wrapper = _recording_wrapper(record, dones)
    algo, vecnorm = build_trpo(
        info.spec, hyperparams, settings.seed, wrap=wrapper, algo_class=fisher_trpo()
    )
    relabel = _Relabel(reward_model, vecnorm)
    curve = _LearningCurve(algo, vecnorm, info, settings, reference, log)

    class Loop(BaseCallback):
        """After each rollout: its learned reward, then fit the reward model on it, and
        evaluate when due."""

        def _on_rollout_end(self) -> None:
            agent = _concat(record)
            relabel(agent, np.stack(dones), self.model, self.locals)
            record.clear()
            dones.clear()
            stats = reward_model.update(expert, agent)
            if progress is not None:
                progress(self.num_timesteps)
            curve.after_rollout(self.num_timesteps, stats)

        def _on_step(self) -> bool:
            return True

    curve.add(0, {})
    algo.learn(total_timesteps=settings.timesteps, callback=Loop())
    steps = int(algo.num_timesteps)
    if curve.points[-1]["post_demo_interactions"] != steps:
        curve.add(steps, {})
    model = curve.policy()
    model.info = {"baseline": settings.method}
    return model, AdversarialResult(
        _metrics(settings, demos, expert, hyperparams, curve, steps), curve.points
    )


def _metrics(
    settings: AdversarialRun,
    demos: Demos,
    expert: RewardBatch,
    hyperparams: dict[str, Any],
    curve: _LearningCurve,
    steps: int,
) -> dict[str, Any]:
    return {
        "baseline": settings.method,
        "env_id": demos.env.env_id,
        "settings": {**asdict(settings), "disc_hidden": list(settings.disc_hidden)},
        "generator": "TRPO (sb3-contrib)",
        "generator_hyperparams": hyperparams,
        "uses_true_actions": NEEDS_ACTIONS[settings.method],
        "demo_episodes": demos.n_episodes,
        "demo_transitions": len(expert),
        "pre_demo_interactions": 0,
        "post_demo_interactions": steps,
        "evaluation_interactions": curve.evaluation_interactions,
        "train_seconds": round(time.perf_counter() - curve.start, 1),
        "final_curve_score": curve.points[-1]["normalized_score"],
        "best_curve_score": max(p["normalized_score"] for p in curve.points),
        "reward_model_curve": curve.reward_points,  # discriminator loss/accuracy or FEM gap
    }
