"""Does coverage rank explorations as their labels do? For each seed, every candidate of
`explore.strategy: auto` is run alone for the domain's full `explore.steps`, its inverse model
fitted and the demos labelled (scored against the withheld actions); `strategy: auto` itself
is run the same way. Its coverage scores are printed beside each candidate's label quality, with
their Spearman rank correlation per seed. One JSON line per run goes to --out.

Example:
    python scripts/exploration_candidates.py --domain mountaincar --seeds 3
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from bco import io
from bco.analysis.audit import score_inferred_actions, spearman
from bco.io.config import settings_for
from bco.stages import bco0
from bco.stages.explore import candidate_label, candidates, explore
from bco.stages.infer import infer_demo_actions
from bco.threads import fixed_threads

REPO = Path(__file__).resolve().parents[1]


def label_quality(transitions, settings, demos, withheld) -> dict[str, float]:
    """Accuracy (discrete) or mean absolute error (continuous) of the labels of `demos`."""
    model, _ = bco0.fit(transitions, settings.inverse_model)
    score = score_inferred_actions(
        infer_demo_actions(demos, model, model_sha256="", iteration=0), withheld
    )
    keys = ("accuracy", "mae")
    return {k: float(score[k]) for k in keys if k in score}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", required=True, help="a domain of params.yaml")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--root", type=Path, default=REPO, help="the project: params, data")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines [default: none]")
    args = parser.parse_args(argv)
    settings = settings_for(args.root / "params.yaml", args.domain)
    folder = args.root / "data" / args.domain
    demos = io.read_demos(folder / "demos.parquet").first_episodes(settings.demos.used)
    withheld = io.read_demo_actions(folder / "demo_actions.withheld.parquet")
    spec = settings.env_spec()
    pool = candidates(spec.describe())
    features = settings.inverse_model.agent_features
    rows = []
    with fixed_threads():
        for seed in range(args.seeds):
            auto = settings.explore.model_copy(update={"strategy": "auto", "seed": seed})
            t = explore(spec, auto, demos=demos, agent_features=features, workers=0)
            scores = {c["label"]: c for c in t.meta["candidates"]}
            quality = label_quality(t, settings, demos, withheld)
            rows.append({"seed": seed, "label": "auto", "chosen": t.meta["chosen"], **quality})
            print(json.dumps(rows[-1]), flush=True)
            for c in pool:
                fixed = settings.explore.model_copy(
                    update={"strategy": "fixed", "seed": seed, **c.__dict__}
                )
                t = explore(spec, fixed, workers=0)
                label = candidate_label(c)
                quality = label_quality(t, settings, demos, withheld)
                rows.append({"seed": seed, "label": label, **scores[label], **quality})
                print(json.dumps(rows[-1]), flush=True)
    for seed in range(args.seeds):
        mine = [r for r in rows if r["seed"] == seed and r["label"] != "auto"]
        key = "accuracy" if "accuracy" in mine[0] else "mae"
        sign = 1 if key == "accuracy" else -1
        for metric in ("coverage", "demo_distance"):
            msign = 1 if metric == "coverage" else -1
            rho = spearman(
                np.array([msign * r[metric] for r in mine]), np.array([sign * r[key] for r in mine])
            )
            shown = "undefined (all tied)" if rho is None else f"{rho:.3f}"
            print(f"seed {seed}: Spearman({metric}, {key}) = {shown} (higher: same ranking)")
    if args.out is not None:
        args.out.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    sys.exit(main())
