"""Probe: do inverse-model ensemble members fitted on bootstrap resamples of the exploration
rank their labels' errors better than members that differ only by seed (the pipeline's)?

For each seed: the pipeline's pre-demonstration work at that seed (the params file's explore
and inverse-model settings, its ensemble), then the same ensemble refitted with member k
weighting each exploration transition by its count in a bootstrap resample (a multinomial
draw of n from n, from its own seed). Both label the first --demos demos and are scored as the
sweep scores them (bco.analysis.audit.score_inferred_actions), and with the uncertainty taken
over action dimensions by their maximum or root mean square instead of their mean (the
audit's). One JSON row per seed:
    python scripts/bootstrap_probe.py --domain reacher --seeds 0-19 > probe.jsonl
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from bco import io, seeds
from bco.analysis.audit import _aligned_truth, row_errors, score_inferred_actions, spearman
from bco.io.config import settings_for
from bco.models import (
    INPUT_TRANSITION,
    ROLE_INVERSE_MODEL,
    Architecture,
    Model,
    TrainConfig,
    transition_features,
)
from bco.stages.infer import infer_demo_actions
from bco.sweeps.cells import pre_demo
from bco.training import fit_model

BOOTSTRAP_STRIDE = 7919
"""Offsets the resample's seed from the member's training seed."""


def bootstrap_ensemble(pre_model: Model, transitions, arch: Architecture, cfg: TrainConfig, seed):
    """The ensemble refitted, member k on its own bootstrap resample, sharing member 0's
    normalisation as the pipeline's members do."""
    idx = list(pre_model.input_indices)
    x = transition_features(transitions.obs, transitions.next_obs, idx)
    members: list[Model] = []
    for k in range(arch.ensemble):
        member_seed = seeds.ensemble_member_seed(seed, k)
        rng = np.random.default_rng(member_seed + BOOTSTRAP_STRIDE)
        counts = rng.multinomial(len(x), np.full(len(x), 1 / len(x))).astype(np.float64)
        shared = None if not members else (members[0].input_mean, members[0].input_std)
        model, _ = fit_model(
            x,
            transitions.actions,
            role=ROLE_INVERSE_MODEL,
            env=transitions.env,
            input_kind=INPUT_TRANSITION,
            input_indices=tuple(idx),
            arch=arch.member,
            config=cfg,
            seed=member_seed,
            weights=counts,
            normalization=shared,
        )
        members.append(model)
    return Model.ensemble_of(members) if len(members) > 1 else members[0]


def _scale_each_episode() -> None:
    """Probe only: every exploration episode's actions scaled by one U(0, 1) draw of its own
    generator (continuous actions, centred ranges), so slow, near-still arms are explored too."""
    from bco import rollout

    original = rollout._RandomActions.__init__

    def init(self, info, rng, repeat=1, exponent=0.0):
        original(self, info, rng, repeat, exponent)
        self.scale = float(rng.uniform())

    def next(self):
        return unscaled(self) * self.scale

    unscaled = rollout._RandomActions.next
    rollout._RandomActions.__init__ = init
    rollout._RandomActions.next = next


def _seeds(text: str) -> list[int]:
    if "-" in text:
        first, last = text.split("-")
        return list(range(int(first), int(last) + 1))
    return [int(s) for s in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="reacher")
    parser.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5")
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument(
        "--episode-amplitude",
        action="store_true",
        help="Explore with each episode's uniform actions scaled by its own U(0, 1) draw.",
    )
    parser.add_argument(
        "--seeded-only", action="store_true", help="Skip the bootstrap refit (aggregations only)."
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.episode_amplitude:
        _scale_each_episode()
    d = settings_for("params.yaml", args.domain)
    demos = io.read_demos(f"data/{args.domain}/demos.parquet").first_episodes(args.demos)
    truth = io.read_demo_actions(f"data/{args.domain}/demo_actions.withheld.parquet")
    arch, cfg = Architecture.of(d.inverse_model), TrainConfig.of(d.inverse_model)
    keys = ("mae", "uncertainty_error_spearman", "least_certain_error", "rest_error")
    for seed in _seeds(args.seeds):
        pre = pre_demo(
            {
                "env_id": d.env_id,
                "env_kwargs": d.env_kwargs,
                "explore": {**d.explore.model_dump(), "seed": seed},
                "inverse_model": {**d.inverse_model.model_dump(), "seed": seed},
            }
        )
        row: dict[str, object] = {"domain": args.domain, "seed": seed, "members": arch.ensemble}
        variants = {"seeded": pre.inverse_model}
        if not args.seeded_only:
            variants["bootstrap"] = bootstrap_ensemble(
                pre.inverse_model, pre.transitions, arch, cfg, seed
            )
        for name, model in variants.items():
            inferred = infer_demo_actions(demos, model, model_sha256="")
            scores = score_inferred_actions(inferred, truth)
            row.update({f"{name}_{k}": scores[k] for k in keys})
            error = row_errors(inferred, _aligned_truth(inferred, truth))
            spread = inferred.std.astype(np.float64)
            row[f"{name}_max_dim_spearman"] = spearman(spread.max(axis=1), error)
            row[f"{name}_rms_dim_spearman"] = spearman(np.sqrt((spread**2).mean(axis=1)), error)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
