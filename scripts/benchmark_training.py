"""Seconds per epoch of the inverse-model fit for torch thread counts and refit sample caps,
measured side by side in one run on a domain's exploration data.

    python scripts/benchmark_training.py --domain ant --threads 1,2 --epochs 3
    python scripts/benchmark_training.py --domain ant --epoch-samples 0,50000
    python scripts/benchmark_training.py --domain ant --batch-sizes 256,1024

Each variant runs in its own process (torch's thread count is per process), `--repeats` times,
interleaved; the figure is the best of the repeats. Uses the domain's params (architecture,
batch size, learning rate) and `data/<domain>/exploration.parquet`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time
import torch
threads, samples, epochs, data, domain, params_file, batch = sys.argv[1:8]
torch.set_num_threads(int(threads))
from bco import io
from bco.io import config
from bco.models import Architecture, TrainConfig
from bco.envs import parse_indices
from bco.stages.inverse_model import fit_inverse_model
p = config.settings_for(params_file, domain).inverse_model.model_dump()
t = io.read_transitions(f"{data}/{domain}/exploration.parquet")
hidden = () if p["hidden"] == "linear" else tuple(int(h) for h in str(p["hidden"]).split(","))
features = p["agent_features"]
n = t.env.obs_dim
indices = tuple(range(n)) if features == "all" else parse_indices(features, n)
cfg = TrainConfig(p["lr"], int(batch) or p["batch_size"], int(epochs), 10**6, p["val_fraction"],
                  epoch_samples=int(samples) or None)
start = time.perf_counter()
fit_inverse_model(t, indices, arch=Architecture(hidden, p["activation"]), config=cfg, seed=0)
print(json.dumps({"seconds_per_epoch": (time.perf_counter() - start) / int(epochs)}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--domain", default="ant")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--epoch-samples", default="0", help="0: every sample")
    parser.add_argument("--batch-sizes", default="0", help="0: the params' batch size")
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--data", default=str(REPO / "data"))
    parser.add_argument("--params", default=str(REPO / "params.yaml"))
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(REPO / "pipeline")}
    times: dict[tuple[str, str, str], list[float]] = {}
    variants = [(t, s, b) for t in args.threads.split(",") for s in args.epoch_samples.split(",")
                for b in args.batch_sizes.split(",")]  # fmt: skip
    for _ in range(args.repeats):
        for threads, samples, batch in variants:
            cmd = [sys.executable, "-c", _CHILD, threads, samples, str(args.epochs),
                   args.data, args.domain, args.params, batch]  # fmt: skip
            done = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if done.returncode:
                sys.exit(done.stderr[-2000:])
            result = json.loads(done.stdout.strip().splitlines()[-1])
            times.setdefault((threads, samples, batch), []).append(result["seconds_per_epoch"])
    first = None
    for (threads, samples, batch), values in times.items():
        best = min(values)
        first = first or best
        print(f"{args.domain}: {threads} thread(s), epoch samples {samples or 'all':>6}, batch "
              f"{batch if batch != '0' else 'params':>6}: {best:7.2f} s/epoch  "
              f"x{first / best:.2f} vs the first")  # fmt: skip


if __name__ == "__main__":
    main()
