"""The adversarial loop's speed (GAIL, GAIfO, FEM) against the raw environment step rate,
measured side by side in one run, for one or more versions of the code.

    python scripts/benchmark_adversarial.py --domains reacher,ant --timesteps 16384
    python scripts/benchmark_adversarial.py --code old=/path/to/old/pipeline --code new=pipeline

Each measurement runs in its own process (`--code LABEL=PATH` puts PATH first on PYTHONPATH, so
two checkouts can be compared on the same machine, interleaved, `--repeats` times); the figure is
generator steps per second of `train_adversarial` (TRPO with the domain's rl-zoo3 block, the
learned reward, the discriminator's updates; the learning curve is off), beside the rate of
bare `env.step` calls with random actions in the same run. Written by hand: what is timed is
this project's loop, which no benchmark tool knows.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time
from bco import io
from bco.io import config
from bco.baselines.adversarial import AdversarialRun, train_adversarial
from bco.settings import AdversarialSettings
domain, data, params_file, method, steps, threads, used = sys.argv[1:8]
import torch
torch.set_num_threads(int(threads))  # as `bco imitate` computes with BCO_TORCH_THREADS
params = config.load_params(params_file)
folder = f"{data}/{domain}"
demos = io.read_demos(f"{folder}/demos.parquet").first_episodes(int(used))
true = io.read_demo_actions(f"{folder}/demo_actions.withheld.parquet")
reference = io.read_reference(f"{data}/experts/{domain}/expert.json")
hyper = config.settings_for(params_file, domain).expert.hyperparams
loop = AdversarialSettings(timesteps=int(steps), eval_every=10**9, eval_episodes=1)
settings = AdversarialRun.of(method, loop, demos.env.obs_dim)
start = time.perf_counter()
_, result = train_adversarial(settings, demos, true, hyperparams=hyper, reference=reference)
seconds = time.perf_counter() - start
print(json.dumps({"steps": result.metrics["post_demo_interactions"], "seconds": seconds}))
"""


def raw_step_rate(env_id: str, steps: int) -> float:
    """Bare env.step calls per second with random actions (resets included)."""
    import gymnasium as gym

    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def loop_rate(code: str, args: argparse.Namespace, domain: str, threads: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(Path(code).resolve()), "BCO_TORCH_THREADS": str(threads)}
    cmd = [sys.executable, "-c", _CHILD, domain, args.data, args.params, args.method,
           str(args.timesteps), str(threads), str(args.demos)]  # fmt: skip
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if done.returncode:
        sys.exit(f"{code}: {done.stderr[-2000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return result["steps"] / result["seconds"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--domains", default="reacher,ant")
    parser.add_argument("--method", default="gail", choices=["gail", "gaifo", "fem"])
    parser.add_argument("--timesteps", type=int, default=16384)
    parser.add_argument("--raw-steps", type=int, default=20000)
    parser.add_argument("--code", action="append", default=[], help="LABEL=PATH (repeatable)")
    parser.add_argument("--threads", default="1", help="torch threads to try, e.g. 1,2")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--demos", type=int, default=10, help="demo trajectories used")
    parser.add_argument("--data", default=str(REPO / "data"))
    parser.add_argument("--params", default=str(REPO / "params.yaml"))
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args()
    codes = dict(c.split("=", 1) for c in args.code) or {"this": str(REPO / "pipeline")}
    sys.path.insert(0, str(REPO / "pipeline"))
    from bco.io import config

    rows = []
    for domain in args.domains.split(","):
        env_id = config.settings_for(args.params, domain).env_id
        raw = raw_step_rate(env_id, args.raw_steps)
        rates: dict[str, list[float]] = {}
        for _ in range(args.repeats):  # interleaved, so drifting load hits every variant alike
            for label, code in codes.items():
                for threads in args.threads.split(","):
                    key = f"{label}, {threads} thread(s)"
                    rates.setdefault(key, []).append(loop_rate(code, args, domain, int(threads)))
        first = None
        for key, values in rates.items():
            best = max(values)
            first = first or best
            rows.append({"domain": domain, "variant": key, "steps_per_s": best,
                         "raw_env_steps_per_s": raw, "share_of_raw": best / raw,
                         "speedup": best / first})  # fmt: skip
            print(
                f"{domain:10s} {key:28s} {best:8.0f} steps/s  raw env {raw:8.0f}/s  "
                f"{best / raw:6.3f} of raw  x{best / first:.2f} vs the first variant"
            )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
