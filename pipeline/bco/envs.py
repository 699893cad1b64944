"""Everything that knows about environments: construction, spaces, and their description.

A domain is data (a gymnasium id, kwargs and agent-specific feature indices in params.yaml),
so a new environment needs no new code here.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from bco.errors import BcoError

DEFAULT_ENV_ID = "CartPole-v1"


@dataclass(frozen=True)
class ActionSpace:
    """The part of a gymnasium action space the models need: discrete n, or a box's bounds."""

    kind: str  # "discrete" or "continuous"
    n: int = 0  # number of discrete actions
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()

    @property
    def is_discrete(self) -> bool:
        return self.kind == "discrete"

    @property
    def dim(self) -> int:
        """Width of the model head: number of classes, or number of action dimensions."""
        return self.n if self.is_discrete else len(self.low)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ActionSpace:
        return cls(kind=d["kind"], n=int(d["n"]), low=tuple(d["low"]), high=tuple(d["high"]))


@dataclass(frozen=True)
class EnvSpec:
    """How to build one environment, and what its spaces look like."""

    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def make(self, render_mode: str | None = None) -> gym.Env:
        """Build the environment. A `module:EnvId` id imports `module` first (it registers
        EnvId), from the current folder as well as the installed packages, so that a project's
        own environment package works from the project folder as it is typed. A Dict
        observation (goal-conditioned robotics) is flattened by gymnasium's FlattenObservation:
        every key's values, the keys in sorted order."""
        if ":" in self.env_id:
            _importable_from_here()
        try:
            # render_mode only when asked for: an env of one's own need not take the argument
            rendering = {} if render_mode is None else {"render_mode": render_mode}
            env = gym.make(self.env_id, **rendering, **self.kwargs)
            if isinstance(env.observation_space, gym.spaces.Dict):
                # Goal-conditioned environments: one flat vector, the keys in sorted order
                return gym.wrappers.FlattenObservation(env)
            return env
        except ImportError as exc:
            module = self.env_id.split(":", 1)[0]
            raise BcoError(
                f"environment {self.env_id!r}: cannot import {module!r} ({exc.msg.split('.')[0]}); "
                f"run from the folder that holds it, or pip install the package"
            ) from None
        except gym.error.Error as exc:
            raise BcoError(
                f"unknown environment {self.env_id!r} ({exc}); pass a registered gymnasium id "
                "such as CartPole-v1, or module:EnvId for an environment your own module "
                "registers (myenvs.point:Point-v0)"
            ) from None
        except TypeError as exc:
            raise BcoError(f"bad env kwargs for {self.env_id}: {exc}") from None
        except Exception as exc:  # the env's own constructor failed: its kwargs are at fault
            raise BcoError(
                f"{self.env_id} with kwargs {self.kwargs} cannot be built: "
                f"{type(exc).__name__}: {exc}"
            ) from None

    def describe(self) -> EnvInfo:
        """The environment's spaces and time step, after one reset and one step: kwargs that
        gymnasium accepts at construction but that break the simulation fail here, as one
        line, rather than deep inside a stage."""
        env = self.make()
        try:
            info = EnvInfo.from_env(self, env)
            try:
                env.reset(seed=0)
                env.step(_neutral_action(info.action_space))
            except Exception as exc:  # any failure of the env's own code is the kwargs' fault
                raise BcoError(
                    f"{self.env_id} with kwargs {self.kwargs} fails on reset or step: "
                    f"{type(exc).__name__}: {exc}"
                ) from None
            return info
        finally:
            env.close()


@dataclass(frozen=True)
class EnvInfo:
    """What artifacts record about their environment, and what loaders check against."""

    env_id: str
    env_kwargs: dict[str, Any]
    obs_dim: int
    action_space: ActionSpace
    max_episode_steps: int | None
    dt: float  # seconds per step, for timestamps
    obs_keys: dict[str, tuple[int, int]] | None = None
    """A flattened Dict observation's layout: each key's [start, end) in the flat vector, in
    the order FlattenObservation lays them out; None for a Box observation."""

    @classmethod
    def from_env(cls, spec: EnvSpec, env: gym.Env) -> EnvInfo:
        obs_space = env.observation_space
        if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
            raise BcoError(
                f"{spec.env_id}: a {type(obs_space).__name__} observation space of shape "
                f"{obs_space.shape}; bco reads flat vectors (Box or Dict spaces): register the "
                "environment wrapped in gymnasium.wrappers.FlattenObservation, in a module of "
                "your own named as module:EnvId"
            )
        act = env.action_space
        if isinstance(act, gym.spaces.Discrete):
            action_space = ActionSpace(kind="discrete", n=int(act.n))
        elif isinstance(act, gym.spaces.Box) and len(act.shape) == 1:
            action_space = ActionSpace(
                kind="continuous",
                low=tuple(float(x) for x in act.low),
                high=tuple(float(x) for x in act.high),
            )
        else:
            raise BcoError(f"{spec.env_id}: only Discrete or flat Box action spaces are supported")
        dt = _time_step(env)
        if not (math.isfinite(dt) and dt > 0):
            raise BcoError(
                f"{spec.env_id} with kwargs {spec.kwargs} has a time step of {dt} s; "
                "kwargs such as frame_skip must keep it positive"
            )
        return cls(
            env_id=spec.env_id,
            env_kwargs=dict(spec.kwargs),
            obs_dim=int(obs_space.shape[0]),
            action_space=action_space,
            max_episode_steps=env.spec.max_episode_steps if env.spec else None,
            dt=dt,
            obs_keys=_flattened_layout(env),
        )

    @property
    def spec(self) -> EnvSpec:
        return EnvSpec(self.env_id, dict(self.env_kwargs))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["action_space"] = self.action_space.to_dict()
        if self.obs_keys is None:
            del d["obs_keys"]  # a Box observation's artifacts keep their bytes
        else:
            d["obs_keys"] = {k: list(v) for k, v in self.obs_keys.items()}
        return d

    def feature_indices(self, text: str | None) -> tuple[int, ...]:
        """Observation indices from '0-3,6-7', 'all', or (a flattened Dict observation) the
        names of its keys, such as 'observation' or 'observation,achieved_goal'."""
        return parse_indices(text, self.obs_dim, self.obs_keys)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EnvInfo:
        return cls(
            env_id=d["env_id"],
            env_kwargs=dict(d.get("env_kwargs") or {}),
            obs_dim=int(d["obs_dim"]),
            action_space=ActionSpace.from_dict(d["action_space"]),
            max_episode_steps=d.get("max_episode_steps"),
            dt=float(d.get("dt", 1.0)),
            obs_keys=_layout_of(d.get("obs_keys")),
        )


def _flattened_layout(env: gym.Env) -> dict[str, tuple[int, int]] | None:
    """Where each key of a Dict observation lies once FlattenObservation has flattened it."""
    if not isinstance(env, gym.wrappers.FlattenObservation):
        return None
    layout, start = {}, 0
    for key, space in env.env.observation_space.spaces.items():
        width = int(gym.spaces.flatdim(space))
        layout[str(key)] = (start, start + width)
        start += width
    return layout


def _layout_of(value: Any) -> dict[str, tuple[int, int]] | None:
    if value is None:
        return None
    return {str(k): (int(v[0]), int(v[1])) for k, v in dict(value).items()}


def _importable_from_here() -> None:
    """Put the current folder on the import path, where `python -m` would have it: a console
    script such as `bco` (and so every dvc stage) starts without it."""
    here = os.getcwd()
    if here not in sys.path and "" not in sys.path:
        sys.path.insert(0, here)


def _time_step(env: gym.Env) -> float:
    """Seconds of simulated time per step: MuJoCo's dt, classic control's tau, else 1."""
    base = env.unwrapped
    for attr in ("dt", "tau"):
        value = getattr(base, attr, None)
        if isinstance(value, int | float):
            return float(value)
    return 1.0


def _neutral_action(space: ActionSpace) -> int | np.ndarray:
    """Action 0, or the middle of the box: a valid action that involves no randomness."""
    if space.is_discrete:
        return 0
    low, high = np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)
    middle = np.where(np.isfinite(low) & np.isfinite(high), (low + high) / 2, 0.0)
    return np.clip(middle, low, high).astype(np.float32)


def parse_env_kwargs(text: str | None) -> dict[str, Any]:
    """Environment kwargs from a JSON object on the command line."""
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BcoError(f"--env-kwargs must be a JSON object: {exc}") from None
    if not isinstance(value, dict):
        raise BcoError("--env-kwargs must be a JSON object, such as '{\"max_episode_steps\": 200}'")
    return value


def parse_indices(
    text: str | None, obs_dim: int, keys: dict[str, tuple[int, int]] | None = None
) -> tuple[int, ...]:
    """Feature indices from '0,1,2,3' or '0-3,6-7'; None or 'all' means every one. With `keys`
    (a flattened Dict observation's layout), a key's name stands for its features."""
    if text is None or text.strip().lower() in ("", "all"):
        return tuple(range(obs_dim))
    indices: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if keys is not None and part in keys:
            indices.extend(range(*keys[part]))
            continue
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
            else:
                lo = hi = int(part)
        except ValueError:
            named = f", or keys of the observation: {', '.join(keys)}" if keys else ""
            raise BcoError(
                f"bad feature indices {text!r}: use a list such as 0,1,6-7{named}"
            ) from None
        if hi < lo:
            raise BcoError(f"bad feature indices {text!r}: the range {part} ends before it starts")
        indices.extend(range(lo, hi + 1))
    bad = [i for i in indices if not 0 <= i < obs_dim]
    if bad:
        raise BcoError(f"feature indices {bad} out of range for a {obs_dim}-dim observation")
    if len(set(indices)) != len(indices):
        raise BcoError(f"feature indices {text!r} repeat an index")
    return tuple(indices)


def colored_actions(
    action_space: ActionSpace, rng: np.random.Generator, n: int, exponent: float
) -> np.ndarray:
    """n random actions in a row whose every marginal is uniform, as `random_actions`', and
    whose sequence is colored noise, power spectrum 1/f^exponent (Eberhard et al., "Pink Noise
    Is All You Need", 2023: 1 is pink, 2 red). Each action dimension's Gaussian colored noise
    (the `colorednoise` package) goes through the normal CDF, then onto the action range, or
    onto the discrete actions by equal quantiles."""
    import colorednoise

    dims = 1 if action_space.is_discrete else len(action_space.low)
    noise = colorednoise.powerlaw_psd_gaussian(exponent, (dims, n), random_state=rng)
    uniform = _normal_cdf(noise).T  # (n, dims), each column uniform on [0, 1)
    if action_space.is_discrete:
        return np.minimum((uniform[:, 0] * action_space.n).astype(np.int64), action_space.n - 1)
    low = np.asarray(action_space.low, dtype=np.float32)
    high = np.asarray(action_space.high, dtype=np.float32)
    return (low + uniform * (high - low)).astype(np.float32)


_normal_cdf = np.vectorize(lambda x: 0.5 * math.erfc(-x / math.sqrt(2.0)), otypes=[np.float64])


def random_actions(action_space: ActionSpace, rng: np.random.Generator, n: int) -> np.ndarray:
    """n uniform random actions, drawn from our own generator so exploration is reproducible."""
    if action_space.is_discrete:
        return rng.integers(0, action_space.n, size=n)
    low = np.asarray(action_space.low, dtype=np.float32)
    high = np.asarray(action_space.high, dtype=np.float32)
    return rng.uniform(low, high, size=(n, len(low))).astype(np.float32)
