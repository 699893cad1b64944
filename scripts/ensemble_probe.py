"""Probe: does an ensemble of inverse models label better, and rank its errors better, than one?

For each seed: the domain's exploration at that seed, K inverse models fitted on it at seeds
seed + 1000 k (the params file's inverse-model settings), each labelling the first 10 demos.
Per seed it prints one JSON row: the mean absolute error of one model's labels and of the
ensemble mean's, and the Spearman rank correlation with the absolute error of one model's
predicted std, of the members' disagreement (std of their means), of their mean predicted std,
and of both combined. Example:
    python scripts/ensemble_probe.py --domain reacher --seeds 0,1,2,3,4 --members 5
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from bco import io
from bco.analysis.audit import spearman
from bco.io.config import settings_for
from bco.models import Architecture, TrainConfig
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.sweeps.cells import pre_demo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="reacher")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--members", type=int, default=5)
    parser.add_argument("--demos", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(1)
    d = settings_for("params.yaml", args.domain)
    demos = io.read_demos(f"data/{args.domain}/demos.parquet").first_episodes(args.demos)
    withheld = io.read_demo_actions(f"data/{args.domain}/demo_actions.withheld.parquet")
    truth_by_row = {
        (int(e), int(f)): a
        for e, f, a in zip(
            withheld.episode_index, withheld.frame_index, withheld.actions, strict=True
        )
    }
    for seed in (int(s) for s in args.seeds.split(",")):
        # Member 0 is the pipeline's pre-demonstration work at this seed; the others refit it
        # from their own seeds.
        pre = pre_demo(
            {
                "env_id": d.env_id,
                "env_kwargs": d.env_kwargs,
                "explore": {**d.explore.model_dump(), "seed": seed},
                "inverse_model": {**d.inverse_model.model_dump(), "seed": seed},
            }
        )
        exploration = pre.transitions
        models = [pre.inverse_model]
        for k in range(1, args.members):
            model, _ = fit_inverse_model(
                exploration, pre.inverse_model.input_indices, arch=Architecture.of(d.inverse_model),
                config=TrainConfig.of(d.inverse_model), seed=seed + 1000 * k,
            )  # fmt: skip
            models.append(model)
        members = [infer_demo_actions(demos, m, model_sha256="") for m in models]
        first = members[0]
        truth = np.stack(
            [
                truth_by_row[(int(e), int(f))]
                for e, f in zip(first.episode_index, first.frame_index, strict=True)
            ]
        ).astype(np.float64)
        space = exploration.env.action_space
        span = np.asarray(space.high) - np.asarray(space.low)
        means = np.stack([m.actions for m in members])
        one_error = np.abs(first.actions - truth).mean(axis=1)
        ensemble_error = np.abs(means.mean(axis=0) - truth).mean(axis=1)
        disagreement = (means.std(axis=0) / span).mean(axis=1)
        predicted = np.mean([(m.std / span).mean(axis=1) for m in members], axis=0)
        row = {
            "domain": args.domain,
            "seed": seed,
            "members": args.members,
            "one_model_mae": float(one_error.mean()),
            "ensemble_mae": float(ensemble_error.mean()),
            "one_model_spearman": spearman((first.std / span).mean(axis=1), one_error),
            "disagreement_spearman": spearman(disagreement, ensemble_error),
            "mean_std_spearman": spearman(predicted, ensemble_error),
            "combined_spearman": spearman(np.hypot(disagreement, predicted), ensemble_error),
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
