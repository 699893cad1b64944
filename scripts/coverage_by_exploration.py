"""Coverage of the demo transitions and inference accuracy, per exploration noise and seed.

For each noise exponent and seed: the domain's exploration (params.yaml's settings, that
exponent and seed), its inverse model, the first `--demos` demos labelled by it; one line each:
exponent, seed, `exploration_coverage`, inferred-action accuracy (or MAE). Example:
    python scripts/coverage_by_exploration.py --domain mountaincar --exponents 0,1 --seeds 0-4
"""

from __future__ import annotations

import argparse

from bco import io
from bco.analysis.audit import score_inferred_actions
from bco.analysis.coverage import exploration_coverage
from bco.envs import parse_indices
from bco.io.config import settings_for
from bco.stages.infer import infer_demo_actions
from bco.sweeps.cells import pre_demo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="mountaincar")
    parser.add_argument("--exponents", default="0,1")
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--demos", type=int, default=10)
    args = parser.parse_args()
    d = settings_for("params.yaml", args.domain)
    demos = io.read_demos(f"data/{args.domain}/demos.parquet").first_episodes(args.demos)
    truth = io.read_demo_actions(f"data/{args.domain}/demo_actions.withheld.parquet")
    for beta in (float(b) for b in args.exponents.split(",")):
        for seed in parse_indices(args.seeds, 1_000_000):
            pre = pre_demo(
                {
                    "env_id": d.env_id,
                    "env_kwargs": d.env_kwargs,
                    "explore": {**d.explore.model_dump(), "noise_exponent": beta, "seed": seed},
                    "inverse_model": {**d.inverse_model.model_dump(), "seed": seed},
                }
            )
            exploration, model = pre.transitions, pre.inverse_model
            inferred = infer_demo_actions(demos, model, model_sha256="")
            covered = exploration_coverage(model, exploration, inferred.obs, inferred.next_obs)
            score = score_inferred_actions(inferred, truth)
            label = (
                f"accuracy {score['accuracy']:.3f}"
                if "accuracy" in score
                else f"mae {score['mae']:.4f}"
            )
            print(f"exponent {beta:g} seed {seed}: coverage {covered['coverage']:.3f}, {label}")


if __name__ == "__main__":
    main()
