"""Rollout speed: exploration and evaluation steps/s beside the raw env.step rate, in one run.

For each domain it measures, in this order and on this machine:
  raw       a single process stepping the environment with pre-drawn random actions, nothing else
  explore   `bco.explore` (uniform random policy), with `--workers` processes
  AsyncVectorEnv  gymnasium's process-based vector env with random actions, the same workers
  evaluate  `bco.evaluate`'s rollouts of the pipeline's cloned policy (data/<domain>/
            policy.safetensors; an untrained one of the same shape if absent), `--workers` processes
and prints each rate with its ratio to raw x workers (the goal: >= 0.85). Machines are noisy, so
only the ratios are meant to be compared, and only within one run.

    python scripts/benchmark_rollouts.py                    # all four domains, all cores
    python scripts/benchmark_rollouts.py --domains ant --seconds 10
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from bco import io
from bco.envs import EnvInfo, random_actions
from bco.io import config
from bco.models import INPUT_STATE, Architecture, Model, hidden_sizes
from bco.rollout import EPISODES_PER_TASK
from bco.stages.evaluate import EvaluateSettings, evaluate
from bco.stages.explore import ExploreSettings, explore
from bco.threads import fixed_threads


def raw_step_rate(info: EnvInfo, seconds: float) -> float:
    """Steps per second of the bare environment in this process (actions drawn beforehand)."""
    env = info.spec.make()
    actions = random_actions(info.action_space, np.random.default_rng(0), 4096)
    if info.action_space.is_discrete:
        actions = [int(a) for a in actions]
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions[:512]:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        steps += 512
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def async_vector_rate(info: EnvInfo, workers: int, seconds: float) -> float:
    """Random-action steps per second of gymnasium's AsyncVectorEnv: the alternative we measured."""
    import gymnasium as gym

    spec = info.spec
    venv = gym.vector.AsyncVectorEnv([spec.make for _ in range(workers)])
    rng = np.random.default_rng(0)
    batches = [random_actions(info.action_space, rng, workers) for _ in range(256)]
    venv.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for batch in batches:
            venv.step(batch)
        steps += len(batches) * workers
    rate = steps / (time.perf_counter() - start)
    venv.close()
    return rate


def untrained_policy(info: EnvInfo, hidden: tuple[int, ...], seed: int = 0) -> Model:
    """A policy of the pipeline's shape with random weights: the same arithmetic per step."""
    rng = np.random.default_rng(seed)
    sizes = [info.obs_dim, *hidden, info.action_space.dim]
    layers = [
        (rng.normal(0, 1 / np.sqrt(n_in), (n_out, n_in)).astype(np.float32),
         np.zeros(n_out, np.float32))
        for n_in, n_out in itertools.pairwise(sizes)
    ]  # fmt: skip
    continuous = not info.action_space.is_discrete
    return Model(
        role="policy",
        env=info,
        architecture=Architecture(hidden, "leaky_relu"),
        input_kind=INPUT_STATE,
        input_indices=tuple(range(info.obs_dim)),
        input_mean=np.zeros(info.obs_dim, np.float32),
        input_std=np.ones(info.obs_dim, np.float32),
        layers=layers,
        log_std=np.zeros(info.action_space.dim, np.float32) if continuous else None,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--domains", default="cartpole,mountaincar,reacher,ant")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seconds", type=float, default=5.0, help="target length of each timing")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args(argv)

    rows = []
    header = f"{'domain':<12}{'raw/s':>10}{'explore/s':>12}{'ratio':>7}"
    header += f"{'evaluate/s':>12}{'ratio':>7}{'AsyncVectorEnv/s':>18}{'ratio':>7}"
    print(f"workers {args.workers}, cores {os.cpu_count()}; ratio = rate / (raw x workers)")
    print(header)
    for name in args.domains.split(","):
        dom = config.settings_for(args.params, name)
        info = dom.env_spec().describe()
        raw = raw_step_rate(info, args.seconds)
        target = raw * args.workers * args.seconds  # steps for about `seconds` of rollouts

        steps = int(max(20_000, target))
        start = time.perf_counter()
        explore(
            info.spec, ExploreSettings(strategy="fixed", steps=steps, seed=0), workers=args.workers
        )
        explore_rate = steps / (time.perf_counter() - start)

        trained = Path("data") / name / "policy.safetensors"
        policy = (
            io.read_model(trained)
            if trained.is_file()
            else untrained_policy(info, hidden_sizes(dom.policy.hidden))
        )
        episode_len = info.max_episode_steps or 1000
        # Whole tasks of EPISODES_PER_TASK episodes, at least 10 per worker, so that the last
        # task does not leave a core idle for long.
        per_round = EPISODES_PER_TASK * args.workers
        episodes = int(max(10 * per_round, target // episode_len))
        episodes = -(-episodes // per_round) * per_round
        start = time.perf_counter()
        table, _ = evaluate(
            policy, EvaluateSettings(episodes=episodes, seed=0), None, workers=args.workers
        )
        eval_rate = int(table.lengths.sum()) / (time.perf_counter() - start)

        vector_rate = async_vector_rate(info, args.workers, args.seconds)

        row = {
            "domain": name,
            "env_id": info.env_id,
            "workers": args.workers,
            "raw_steps_per_s": raw,
            "explore_steps_per_s": explore_rate,
            "explore_ratio": explore_rate / (raw * args.workers),
            "evaluate_steps_per_s": eval_rate,
            "evaluate_ratio": eval_rate / (raw * args.workers),
            "async_vector_env_steps_per_s": vector_rate,
            "async_vector_env_ratio": vector_rate / (raw * args.workers),
        }
        rows.append(row)
        print(
            f"{name:<12}{raw:>10.0f}{explore_rate:>12.0f}{row['explore_ratio']:>7.2f}"
            f"{eval_rate:>12.0f}{row['evaluate_ratio']:>7.2f}"
            f"{vector_rate:>18.0f}{row['async_vector_env_ratio']:>7.2f}",
            flush=True,
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    with fixed_threads():  # as the `bco` command computes
        sys.exit(main())
