"""Probe: does averaging K cloned policies (BCO(0)'s, on the same inferred labels) score higher
than the one policy the pipeline clones?

Per seed: the pipeline's pre-demonstration work at that seed (exploration, inverse model), the
first `--demos` demos labelled by it, K policies cloned from those labels at the member seeds
of bco.seeds (member 0 is the pipeline's policy), and both the single policy and the members'
mean action evaluated by the domain's evaluation protocol. One JSON row per seed. Example:
    python scripts/policy_ensemble_probe.py --domain reacher --seeds 0,1,2 --members 5
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass

import numpy as np
import torch

from bco import io, seeds
from bco.io.config import settings_for
from bco.models import Architecture, Model, TrainConfig
from bco.stages.clone import behavioral_clone, sample_weights
from bco.stages.evaluate import evaluate
from bco.stages.infer import infer_demo_actions
from bco.sweeps.cells import pre_demo


@dataclass
class MeanPolicy:
    """The members' mean action (continuous) as the rollout sees a policy."""

    members: list[Model]

    def __getattr__(self, name: str):  # env, features, greedy, ... of member 0
        return getattr(self.members[0], name)

    def forward(self, features: np.ndarray) -> np.ndarray:
        return np.mean([m.forward(features) for m in self.members], axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="reacher")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--members", type=int, default=5)
    parser.add_argument("--demos", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(1)
    d = settings_for("params.yaml", args.domain)
    demos = io.read_demos(f"data/{args.domain}/demos.parquet", args.demos)
    reference = io.read_reference(f"data/experts/{args.domain}/expert.json")
    for seed in (int(s) for s in args.seeds.split(",")):
        pre = pre_demo(
            {
                "env_id": d.env_id,
                "env_kwargs": d.env_kwargs,
                "explore": {**d.explore.model_dump(), "seed": seed},
                "inverse_model": {**d.inverse_model.model_dump(), "seed": seed},
            }
        )
        x = infer_demo_actions(demos, pre.inverse_model, model_sha256="")
        weights = sample_weights(x, d.policy.weighting, d.policy.drop_fraction)
        members = [
            behavioral_clone(
                x.env,
                x.obs,
                x.actions,
                arch=Architecture.of(d.policy),
                config=TrainConfig.of(d.policy),
                seed=seeds.ensemble_member_seed(seed, k),
                weights=weights,
            )[0]
            for k in range(args.members)
        ]
        one = evaluate(members[0], d.evaluate, reference)[1].normalized_score
        mean = evaluate(MeanPolicy(members), d.evaluate, reference)[1].normalized_score
        row = {"domain": args.domain, "seed": seed, "members": args.members}
        print(json.dumps({**row, "one_policy": one, "mean_policy": mean}), flush=True)


if __name__ == "__main__":
    main()
