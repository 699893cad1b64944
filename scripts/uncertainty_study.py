"""BCO(0) with and without the inverse model's uncertainty, over seeds, as sweep cells on Ray.

    unshare -n sh -c 'ip link set lo up; exec python scripts/uncertainty_study.py \\
        --domains mountaincar,reacher,ant --seeds 5 --out reports/uncertainty.json'

Variants: the paper's model and cloning; an input-dependent std head (continuous actions);
cloning weighted by confidence; cloning without the 10% most uncertain transitions. Each
overrides the cells' settings (inverse_model.std_head, policy.weighting; not params.yaml keys
yet), run as BCO(0) cells of the demo
count the pipeline uses (demos.used) at seeds 0..N-1; the cells of one domain, seed and head
share their exploration and inverse model. Prints, per domain and variant, the normalized
score (mean and standard error over seeds), the Spearman correlation of uncertainty with the
actual error of the inferred actions, and the error of the 10% least certain against the rest.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from bco import io
from bco.io import config
from bco.io import sweeps as sweep_io
from bco.sweeps import driver, grid
from bco.sweeps.cells import DomainInputs

REPO = Path(__file__).resolve().parents[1]


def _variant(std_head: str, weighting: str) -> dict[str, Any]:
    return {
        "inverse_model": {"std_head": std_head},
        "policy": {"weighting": weighting, "drop_fraction": 0.1},
    }


# Each sets both options, so a variant means the same whatever params.yaml's defaults are.
VARIANTS: dict[str, dict[str, Any]] = {
    "paper": _variant("fixed", "none"),
    "confidence": _variant("fixed", "confidence"),
    "drop10": _variant("fixed", "drop"),
    "input-std": _variant("input", "none"),
    "input-std+confidence": _variant("input", "confidence"),
    "input-std+drop10": _variant("input", "drop"),
}


def _plans(
    domains: list[str], seeds: range, variants: list[str]
) -> tuple[list[tuple[str, grid.CellPlan]], dict]:
    params = config.check_params(REPO / "params.yaml")
    study = config.check_study(REPO / "paper" / "params.yaml", params)
    inputs, digests = {}, {}
    for d in domains:
        demos, actions, reference, hashes = sweep_io.read_domain_inputs(REPO / "data", d)
        inputs[d], digests[d] = DomainInputs(demos, actions, reference), grid.digest(hashes)
    out = []
    for d in domains:  # seed by seed, so that a study stopped early has whole seeds
        discrete = inputs[d].demos.env.action_space.is_discrete
        for seed in seeds:
            for name in variants:
                override = VARIANTS[name]
                if discrete and override["inverse_model"]["std_head"] == "input":
                    continue  # a softmax head's confidence already depends on the input
                if not discrete and name == "drop10":
                    continue  # the paper's fixed std ranks no transition above another
                base = grid.domain_settings(params, study, d)
                for section, values in override.items():
                    base[section] = {**base[section], **values}
                cell = grid.Cell(d, grid.BCO0, params.domains[d].demos.used, seed)
                out.append((name, grid.plan_cell(cell, base, digests[d], "uncertainty-study")))
    return out, inputs


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def mean_se(key: str) -> tuple[float | None, float | None]:
        values = [r[key] for r in rows if r.get(key) is not None]
        if not values:
            return None, None
        m = sum(values) / len(values)
        var = sum((v - m) ** 2 for v in values) / (len(values) - 1) if len(values) > 1 else 0.0
        return m, math.sqrt(var / len(values))

    out: dict[str, Any] = {"seeds": len(rows)}
    for key in ("normalized_score", "uncertainty_error_spearman", "least_certain_error",
                "rest_error", "least_certain_wrong_share", "inference_accuracy",
                "inference_mae"):  # fmt: skip
        m, se = mean_se(key if key.startswith(("normalized", "inference")) else f"inference_{key}")
        if m is not None:
            out[key] = {"mean": m, "stderr": se}
    out["scores"] = [r["normalized_score"] for r in sorted(rows, key=lambda r: r["seed"])]
    out["rows"] = sorted(rows, key=lambda r: r["seed"])
    return out


def _earlier_rows(path: Path) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """The per-seed rows of an earlier output of this script, by domain and variant."""
    table = io.read_json(path)["domains"]
    return {d: {v: s["rows"] for v, s in by.items()} for d, by in table.items()}


def _finished(path: Path) -> dict[str, dict[str, Any]]:
    if not path.is_file():
        return {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {row["cell"]: row for row in rows}


def _keep(path: Path | None, variant_of: dict[str, str], plan: Any, row: dict[str, Any]) -> None:
    """Print the finished cell; with --rows, append it there."""
    name = variant_of[plan.key]
    print(f"{row['domain']} seed {row['seed']} {name}: score {row['normalized_score']:.3f} "
          f"({row['seconds']:.0f} s)", flush=True)  # fmt: skip
    if path is not None:
        with path.open("a") as f:
            f.write(json.dumps(row) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--domains", default="mountaincar,reacher")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument(
        "--merge", type=Path, help="an earlier output whose rows (other seeds) join these"
    )
    parser.add_argument("--out", type=Path, default=REPO / "reports" / "uncertainty.json")
    parser.add_argument(
        "--rows", type=Path, help="JSON lines of finished cells: appended as each finishes, "
        "read back on a rerun (its cells are not run again); --stop-after needs it",
    )  # fmt: skip
    parser.add_argument(
        "--summarize", action="store_true", help="only write --out from --rows (and --merge)"
    )
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    named, inputs = _plans(args.domains.split(","), seeds, args.variants.split(","))
    variant_of = {plan.key: name for name, plan in named}
    done = _finished(args.rows) if args.rows else {}
    todo = [plan for _, plan in named if plan.key not in done]
    if todo and not args.summarize:
        driver.connect()
        outcome = driver.run_sweep(
            todo, inputs, save=lambda plan, row: _keep(args.rows, variant_of, plan, row),
            scratch=Path("/tmp/bco-uncertainty"), model_hash=io.model_sha256,
        )  # fmt: skip
        assert not outcome.failures, outcome.failures[0].message
        done.update({row["cell"]: row for row in outcome.rows})
    results = _earlier_rows(args.merge) if args.merge else {}
    for row in (done[plan.key] for _, plan in named if plan.key in done):
        by_variant = results.setdefault(row["domain"], {})
        name = variant_of[row["cell"]]
        by_variant[name] = [r for r in by_variant.get(name, []) if r["seed"] != row["seed"]]
        by_variant[name].append(row)
    table = {d: {v: _summary(rows) for v, rows in by.items()} for d, by in results.items()}
    io.write_json(args.out, {"domains": table})
    for d, by in table.items():
        for v, s in by.items():
            score, rho = s["normalized_score"], s.get("uncertainty_error_spearman")
            rho_text = f"{rho['mean']:.3f}" if rho else "-"
            print(f"{d:12} {v:22} score {score['mean']:.3f} ± {score['stderr']:.3f} "
                  f"({s['seeds']} seeds)  spearman {rho_text}")  # fmt: skip


if __name__ == "__main__":
    main()
