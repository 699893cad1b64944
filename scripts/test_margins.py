"""The spread over seeds of every learning claim the tests make, so each test's threshold can
sit far outside it (docs/development.md). Each claim runs the test's own computation with every
seed it draws set from one seed, for seeds 0..N-1, and records the statistic the test asserts.

    python scripts/test_margins.py --seeds 10 --out reports/test_margins.json
    ATEN_CPU_CAPABILITY=default python scripts/test_margins.py --seeds 10 \
        --out reports/test_margins.json

Results merge into --out under the CPU capability torch used, so runs under other kernels sit
side by side; the tests' docstrings quote the minimum, median and maximum printed here.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests import claims  # noqa: E402

from bco import io  # noqa: E402
from bco.analysis.audit import audit_inferred_actions, score_inferred_actions  # noqa: E402
from bco.envs import EnvSpec, parse_indices  # noqa: E402
from bco.models import STD_INPUT, Architecture, TrainConfig  # noqa: E402
from bco.settings import DemosSettings  # noqa: E402
from bco.stages.clone import behavioral_clone  # noqa: E402
from bco.stages.demos import record_demos  # noqa: E402
from bco.stages.evaluate import EvaluateSettings, evaluate  # noqa: E402
from bco.stages.explore import ExploreSettings, explore  # noqa: E402
from bco.stages.infer import infer_demo_actions  # noqa: E402
from bco.stages.inverse_model import fit_inverse_model  # noqa: E402

FAST_TRAIN = TrainConfig(
    learning_rate=1e-2, batch_size=64, max_epochs=200, patience=10, val_fraction=0.3
)
LINEAR = Architecture(())
EXPERTS = REPO / "data" / "experts"


def _expert(domain: str):
    return io.read_model(EXPERTS / domain / "policy.safetensors", role="expert")


def _reference(domain: str):
    return io.read_reference(EXPERTS / domain / "expert.json")


def cartpole_bco0(seed: int) -> dict[str, float]:
    """tests/test_learning.py: the CartPole fixture's BCO(0), BC and shuffled-label policies."""
    demos, true = record_demos(
        _expert("cartpole"), DemosSettings(episodes=3, seed=100 + seed, max_transitions=200)
    )
    data = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=1000, seed=seed))
    idm, metrics = fit_inverse_model(data, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=seed)
    inferred = infer_demo_actions(demos, idm, model_sha256="")
    policy, _ = behavioral_clone(
        demos.env, inferred.obs, inferred.actions, arch=LINEAR, config=FAST_TRAIN, seed=seed
    )
    rows, _ = demos.transition_rows()
    bc, _ = behavioral_clone(
        demos.env, demos.obs[rows], true.actions, arch=LINEAR, config=FAST_TRAIN, seed=seed
    )
    shuffled_labels = np.random.default_rng(seed).integers(0, 2, size=len(rows))
    guess, _ = behavioral_clone(
        demos.env, demos.obs[rows], shuffled_labels, arch=LINEAR, config=FAST_TRAIN, seed=seed
    )
    reference = _reference("cartpole")
    score = {
        name: evaluate(p, EvaluateSettings(episodes=20, seed=123 + seed), reference)[
            1
        ].normalized_score
        for name, p in (("bco0", policy), ("bc", bc), ("shuffled", guess))
    }
    return {
        "accuracy": score_inferred_actions(inferred, true)["accuracy"],
        "val_accuracy": metrics["val_accuracy"],
        "bco0_score": score["bco0"],
        "bc_score": score["bc"],
        "shuffled_score": score["shuffled"],
    }


def pendulum_inverse_model(seed: int) -> dict[str, float]:
    """tests/test_learning.py: Pendulum's torque from (s, s'), against predicting the mean."""
    data = explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=4000, seed=seed))
    arch = Architecture((64, 64), "leaky_relu")
    model, metrics = fit_inverse_model(data, (0, 1, 2), arch=arch, config=FAST_TRAIN, seed=seed)
    held_out = explore(
        EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=500, seed=99 + seed)
    )
    pred = model.act(model.features(held_out.obs, held_out.next_obs))
    baseline = float(held_out.actions.std())
    rmse = float(np.sqrt(((pred - held_out.actions) ** 2).mean()))
    return {
        "rmse_over_baseline": rmse / baseline,
        "std_over_baseline": metrics["std"][0] / baseline,
    }


def reacher_inverse_model(seed: int) -> dict[str, float]:
    """tests/test_reacher.py: the arm's IDM labels the expert's demos (correlation, error)."""
    data = explore(EnvSpec("Reacher-v5"), ExploreSettings(strategy="fixed", steps=5000, seed=seed))
    train = TrainConfig(
        learning_rate=1e-3, batch_size=64, max_epochs=300, patience=30, val_fraction=0.3
    )
    arch = Architecture((100, 100), "leaky_relu")
    indices = parse_indices("0-3,6-7", 10)
    model, _ = fit_inverse_model(data, indices, arch=arch, config=train, seed=seed)
    demos, true = record_demos(
        _expert("reacher"), DemosSettings(episodes=10, seed=100 + seed, max_transitions=50)
    )
    rows_t, rows_t1 = demos.transition_rows()
    pred = model.act(model.features(demos.obs[rows_t], demos.obs[rows_t1]))
    return claims.torque_tracking(pred, true.actions)


def reacher_uncertainty(seed: int) -> dict[str, float | None]:
    """tests/test_uncertainty.py before: the input-std head's rank correlation on Reacher."""
    data = explore(EnvSpec("Reacher-v5"), ExploreSettings(strategy="fixed", steps=4000, seed=seed))
    train = TrainConfig(
        learning_rate=1e-3, batch_size=64, max_epochs=150, patience=20, val_fraction=0.3
    )
    arch = Architecture((100, 100), "leaky_relu", std_head=STD_INPUT)
    model, _ = fit_inverse_model(
        data, parse_indices("0-3,6-7", 10), arch=arch, config=train, seed=seed
    )
    demos, true = record_demos(
        _expert("reacher"), DemosSettings(episodes=10, max_transitions=50, seed=100 + seed)
    )
    inferred = infer_demo_actions(demos, model, model_sha256="")
    score = score_inferred_actions(inferred, true)
    groups = audit_inferred_actions(inferred, true)["error_by_uncertainty"]
    return {
        "spearman": score["uncertainty_error_spearman"],
        "least_over_rest": score["least_certain_error"] / score["rest_error"],
        "last_tenth_minus_first": groups[-1]["mean_error"] - groups[0]["mean_error"],
    }


def synthetic_uncertainty(seed: int) -> dict[str, float | None]:
    """tests/test_uncertainty.py: the known-answer problem of claims.heteroscedastic."""
    return claims.audit_statistics(seed)


def input_std_levels(seed: int) -> dict[str, float]:
    """tests/test_uncertainty.py: the input head finds noise levels 0.05 and 0.5."""
    low, high, fixed = claims.noise_levels(seed)
    return {"low_over_0.05": low / 0.05, "high_over_0.5": high / 0.5, "fixed_std": fixed}


def weighted_labels(seed: int) -> dict[str, float]:
    """tests/test_uncertainty.py: zero weights on wrong labels raise held-out accuracy."""
    return claims.weighting_gain(seed)


def mountaincar_short_exploration(seed: int) -> dict[str, float]:
    """tests/test_bco_alpha.py: claims.bco_alpha_inference_gain."""
    return claims.bco_alpha_inference_gain(seed)


def gail_cartpole(seed: int) -> dict[str, float]:
    """tests/test_adversarial.py: GAIL on CartPole, 60k steps, from the first curve point."""
    import yaml

    from bco.baselines.adversarial import AdversarialRun, train_adversarial
    from bco.settings import AdversarialSettings

    demos, true = record_demos(
        _expert("cartpole"), DemosSettings(episodes=3, seed=100, max_transitions=200)
    )
    trpo = yaml.safe_load((REPO / "params.yaml").read_text())["domains"]["cartpole"]["expert"]
    settings = AdversarialRun.of(
        "gail",
        AdversarialSettings(timesteps=60_000, eval_every=20_000, eval_episodes=5, seed=seed + 1),
        demos.env.obs_dim,
    )
    reference = _reference("cartpole")
    model, result = train_adversarial(
        settings, demos, true, hyperparams=trpo["hyperparams"], reference=reference
    )
    _, final = evaluate(model, EvaluateSettings(episodes=20, seed=1_000_000), reference)
    return {"first": result.curve[0]["normalized_score"], "final": final.normalized_score}


CLAIMS: dict[str, Callable[[int], dict[str, float | None]]] = {
    f.__name__: f
    for f in (
        cartpole_bco0,
        pendulum_inverse_model,
        reacher_inverse_model,
        reacher_uncertainty,
        synthetic_uncertainty,
        input_std_levels,
        weighted_labels,
        mountaincar_short_exploration,
        gail_cartpole,
    )
}


def summarize(values: list[float | None]) -> dict[str, float | int | None]:
    known = [v for v in values if v is not None]
    if not known:
        return {"n": 0}
    return {
        "n": len(known),
        "min": min(known),
        "median": statistics.median(known),
        "max": max(known),
        "mean": statistics.fmean(known),
        "sd": statistics.stdev(known) if len(known) > 1 else 0.0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--claims", default=",".join(CLAIMS), help="comma-separated")
    parser.add_argument("--out", type=Path, default=REPO / "reports" / "test_margins.json")
    args = parser.parse_args()
    torch.set_num_threads(1)  # as the tests run
    capability = torch.backends.cpu.get_cpu_capability()
    report = json.loads(args.out.read_text()) if args.out.is_file() else {}
    for name in args.claims.split(","):
        start, rows = time.perf_counter(), []
        for seed in range(args.seeds):
            rows.append(CLAIMS[name](seed))
        stats = {key: summarize([r[key] for r in rows]) for key in rows[0]}
        entry = {"seeds": args.seeds, "per_seed": rows, "summary": stats}
        report.setdefault(name, {})[capability] = entry
        took = time.perf_counter() - start
        print(f"{name} [{capability}, {args.seeds} seeds, {took:.0f} s]")
        for key, s in stats.items():
            if s["n"]:
                print(f"  {key}: min {s['min']:.4g} median {s['median']:.4g} max {s['max']:.4g}")
        args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
