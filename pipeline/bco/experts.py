"""Experts: TRPO (sb3-contrib, the paper's algorithm) with rl-zoo3's settings, exported to bco's
own safetensors model so that demos never unpickle anything.

Experts are inputs to the pipeline, committed in git under data/experts/<domain>/, and trained
by `bco expert train` rather than by `dvc repro`: training takes minutes to hours.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bco import activations, seeds
from bco.envs import EnvInfo, EnvSpec
from bco.errors import BcoError
from bco.models import INPUT_STATE, ROLE_EXPERT, Architecture, Model
from bco.rollout import run_episodes
from bco.settings import ExpertSettings
from bco.types import LogFn
from bco.zoo import ZOO_KEYS

# The export check feeds the policy observations sampled from the space, kept within +-this:
# unbounded spaces would otherwise sample values no policy ever sees.
_CHECK_BOUND = 10.0


def train_expert(
    spec: EnvSpec,
    hyperparams: dict[str, Any],
    settings: ExpertSettings,
    *,
    log: LogFn = print,
    on_checkpoint: Callable[[Model], None] | None = None,
) -> tuple[Model, dict[str, Any]]:
    """Train TRPO with the given rl-zoo3 block; return the exported policy and its summary.

    Training ends after `n_timesteps`, or earlier once the mean training return of the last 100
    episodes reaches `stop_at_return` (a deterministic rule, unlike a wall-clock budget). Every
    `checkpoint_every` steps the current actor is exported and handed to `on_checkpoint`, so a
    long run that has to be cut off still leaves a usable policy.
    """
    info = spec.describe()
    timesteps = int(float(hyperparams["n_timesteps"]))
    algo, vecnorm = build_trpo(spec, hyperparams, settings.seed)
    curve: list[dict[str, float]] = []
    start = time.perf_counter()
    callback = _training_callback(settings, curve, start, log, on_checkpoint, vecnorm, info)
    algo.learn(total_timesteps=timesteps, callback=callback)
    train_seconds = time.perf_counter() - start

    model = export_policy(algo, vecnorm, info)
    _check_export(algo, vecnorm, model)
    seed, episodes = settings.seed, settings.eval_episodes
    expert_eps = run_episodes(
        info, model, episodes, seeds.EXPERT_EVALUATION_OFFSET + seed, deterministic=True
    )
    random_eps = run_episodes(
        info, None, episodes, seeds.RANDOM_EVALUATION_OFFSET + seed, deterministic=False
    )
    exp_r = np.array([e.total_return for e in expert_eps])
    rnd_r = np.array([e.total_return for e in random_eps])
    summary = {
        "env_id": spec.env_id,
        "env_kwargs": spec.kwargs,
        "algorithm": "TRPO (sb3-contrib)",
        "hyperparams": hyperparams,
        "seed": seed,
        "train_timesteps": int(algo.num_timesteps),
        "max_timesteps": timesteps,
        "stop_at_return": settings.stop_at_return,
        "train_seconds": round(train_seconds, 1),
        "eval_episodes": episodes,
        "expert_return": float(exp_r.mean()),
        "expert_return_std": float(exp_r.std()),
        "random_return": float(rnd_r.mean()),
        "random_return_std": float(rnd_r.std()),
        "learning_curve": curve,
    }
    model.info = {"summary": {k: summary[k] for k in ("expert_return", "random_return", "seed")}}
    return model, summary


def _training_callback(
    settings: ExpertSettings,
    curve: list[dict[str, float]],
    start: float,
    log: LogFn,
    on_checkpoint: Callable[[Model], None] | None,
    vecnorm: Any,
    info: EnvInfo,
) -> Any:
    """An SB3 callback: records the learning curve, stops at the target, hands out checkpoints."""
    from stable_baselines3.common.callbacks import BaseCallback

    stop_at_return, checkpoint_every = settings.stop_at_return, settings.checkpoint_every

    class Curve(BaseCallback):
        last_checkpoint = 0
        reached = False

        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            if not buf:
                return
            mean = float(np.mean([e["r"] for e in buf]))
            elapsed = time.perf_counter() - start
            curve.append(
                {"timesteps": int(self.num_timesteps), "mean_return": mean, "seconds": elapsed}
            )
            log(f"  {self.num_timesteps:>9d} steps {elapsed:7.0f} s  training return {mean:9.2f}")
            if stop_at_return is not None and len(buf) >= 20 and mean >= stop_at_return:
                Curve.reached = True
            due = self.num_timesteps - Curve.last_checkpoint >= checkpoint_every > 0
            if on_checkpoint is not None and due:
                Curve.last_checkpoint = self.num_timesteps
                on_checkpoint(export_policy(self.model, vecnorm, info))

        def _on_step(self) -> bool:
            return not Curve.reached

    return Curve()


def build_trpo(
    spec: EnvSpec,
    hyperparams: dict[str, Any],
    seed: int,
    wrap: Any = None,
    algo_class: type | None = None,
) -> tuple[Any, Any]:
    """TRPO on vectorised envs as an rl-zoo3 block describes it; returns (algo, VecNormalize|None).

    `wrap`, if given, wraps the raw vectorised env before normalisation (the adversarial
    baselines put their learned reward there, so that it sees unnormalised observations);
    `algo_class` replaces sb3-contrib's TRPO by a subclass (the baselines' generator).
    """
    import torch
    from sb3_contrib import TRPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    n_envs = int(hyperparams.get("n_envs", 1))
    venv = make_vec_env(spec.env_id, n_envs=n_envs, seed=seed, env_kwargs=spec.kwargs)
    if wrap is not None:
        venv = wrap(venv)
    vecnorm = None
    if bool(hyperparams.get("normalize", False)):
        venv = vecnorm = VecNormalize(venv, norm_obs=True, norm_reward=True)
    kwargs = {k: v for k, v in hyperparams.items() if k not in ZOO_KEYS}
    if "policy_kwargs" in hyperparams:
        kwargs["policy_kwargs"] = _policy_kwargs(hyperparams["policy_kwargs"])
    trpo = algo_class or TRPO
    algo = trpo(hyperparams.get("policy", "MlpPolicy"), venv, seed=seed, verbose=0, **kwargs)
    return algo, vecnorm


def _policy_kwargs(value: Any) -> dict[str, Any]:
    """rl-zoo3 writes policy_kwargs as a Python expression; accept a mapping instead."""
    out = dict(value)
    if "activation_fn" in out:
        out["activation_fn"] = activations.torch_module(out["activation_fn"])
    return out


def export_policy(algo: Any, vecnorm: Any, info: EnvInfo, role: str = ROLE_EXPERT) -> Model:
    """Copy an SB3 MlpPolicy actor (and VecNormalize's statistics) into a bco Model."""
    from torch import nn

    policy = algo.policy
    act_fn = policy.activation_fn
    activation = activations.named(act_fn)
    if activation is None:
        raise BcoError(f"cannot export an SB3 policy with activation {act_fn}")
    linears = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
    linears.append(policy.action_net)
    layers = [
        (lin.weight.detach().numpy().copy(), lin.bias.detach().numpy().copy()) for lin in linears
    ]
    d = info.obs_dim
    if vecnorm is not None:
        mean = vecnorm.obs_rms.mean.astype(np.float32)
        std = np.sqrt(vecnorm.obs_rms.var + vecnorm.epsilon).astype(np.float32)
        clip = float(vecnorm.clip_obs)
    else:
        mean, std, clip = np.zeros(d, np.float32), np.ones(d, np.float32), None
    log_std = None
    if not info.action_space.is_discrete:
        log_std = policy.log_std.detach().numpy().copy()
    return Model(
        role=role,
        env=info,
        architecture=Architecture(tuple(lin.out_features for lin in linears[:-1]), activation),
        input_kind=INPUT_STATE,
        input_indices=tuple(range(d)),
        input_mean=mean,
        input_std=std,
        layers=layers,
        log_std=log_std,
        input_clip=clip,
    )


def _check_export(algo: Any, vecnorm: Any, model: Model) -> None:
    """The exported numpy policy must choose the same actions as SB3 itself."""
    env = model.env.spec.make()
    obs = np.stack([env.observation_space.sample() for _ in range(256)]).astype(np.float32)
    env.close()
    obs = np.clip(obs, -_CHECK_BOUND, _CHECK_BOUND)
    sb3_in = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
    expected, _ = algo.predict(sb3_in, deterministic=True)
    ours = model.act(model.features(obs))
    if model.action_space.is_discrete:
        agree = float(np.mean(expected == ours))
        ok = agree > 0.99
    else:
        low, high = np.array(model.action_space.low), np.array(model.action_space.high)
        ok = np.allclose(np.clip(expected, low, high), ours, atol=1e-4)
        agree = float(ok)
    if not ok:
        raise BcoError(f"exported expert disagrees with SB3 (agreement {agree:.3f})")
