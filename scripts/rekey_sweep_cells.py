"""Move stored sweep cells from one code version to the current one, without rerunning them.

Only for a change that keeps every cell's numbers: a change of how the code version is computed,
or of code that computes the same numbers in the cells (check by rerunning a few cells, see
docs/guides/sweeps.md). Each cell of the current grid that is stored under the given old
versions is rewritten under its current key; cells of other versions stay (`bco sweep --prune`
deletes those). Without --code, lists the versions the store holds.

With --auto-choice, also for a change of how an auto exploration chooses its candidate (the
ranking in bco.stages.explore), which keeps the numbers of every cell whose choice it keeps:
each BCO(0) and BCO(alpha) cell of an auto exploration moves only where the current code,
exploring with the cell's settings and demos, chooses what the BCO(0) cell of the same
pre-demonstration work chose (its row's exploration_chosen); the others stay, for `bco sweep`
to rerun.

    python scripts/rekey_sweep_cells.py --code OLD --adversarial-code OLD_ADV [--dry-run]
        [--auto-choice]
"""

from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

from bco import layout, pipelines
from bco.envs import EnvSpec
from bco.io import config
from bco.io import sweeps as store_io
from bco.settings import ExploreSettings
from bco.stages.explore import explore
from bco.sweeps import grid
from bco.types import Demos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=Path, default=layout.DATA / "sweeps")
    parser.add_argument("--code", help="The code version of the BCO and BC cells to move.")
    parser.add_argument("--adversarial-code", help="That of the GAIL, GAIfO and FEM cells.")
    parser.add_argument("--dry-run", action="store_true")
    parser.add_argument(
        "--auto-choice",
        action="store_true",
        help="move auto explorations' cells only where the current code chooses as they did",
    )
    args = parser.parse_args()
    store = store_io.CellStore(args.sweeps)
    if args.code is None:
        found = collections.Counter(
            json.loads(p.read_text())["code_version"] for p in store.folder.glob("*/*.json")
        )
        for version, count in found.most_common():
            print(f"{version}  {count} cells")
        return
    params = config.check_params(layout.PARAMS)
    study = config.check_study(pipelines.STUDY_PARAMS, params)
    assert study.sweep is not None
    digests, demos = {}, {}
    for domain in study.sweep.domains:
        demos[domain], *_, hashes = store_io.read_domain_inputs(layout.DATA, domain)
        digests[domain] = grid.digest(hashes)
    old = args.code, args.adversarial_code or args.code
    new = store_io.code_version(), store_io.code_version(adversarial=True)
    before = grid.expand(params, study, inputs=digests, code=old[0], adversarial_code=old[1])
    after = grid.expand(params, study, inputs=digests, code=new[0], adversarial_code=new[1])
    chosen_before = _auto_choices(store, before) if args.auto_choice else {}
    chosen_now: dict[str, list[str]] = {}
    moved = kept = 0
    for was, now in zip(before, after, strict=True):
        assert was.cell == now.cell and was.settings == now.settings
        source = store.path(was.cell.domain, was.key)
        if not source.is_file():
            continue
        record = json.loads(source.read_text())
        stored_as = json.loads(json.dumps(was.settings, default=str))
        assert record["code_version"] == was.code and record["settings"] == stored_as
        if args.auto_choice and _is_auto(was):
            key = str(was.pre_demo_key)
            if key not in chosen_now:
                chosen_now[key] = _choice_now(was, demos[was.cell.domain])
            if chosen_before.get(key) != chosen_now[key]:
                print(f"{was.cell.label}: chose {chosen_before.get(key)}, now {chosen_now[key]}")
                kept += 1
                continue
        moved += 1
        if not args.dry_run:
            row = {**record["row"], "cell": now.key}
            store.save(now.cell.domain, now.key, row, now.settings, now.code)
            source.unlink()
    print(f"{moved} of {len(before)} cells moved from {old[0][:12]} to {new[0][:12]}")
    if args.auto_choice:
        print(f"{kept} cells kept under {old[0][:12]}: their exploration now chooses otherwise")


def _is_auto(plan: grid.CellPlan) -> bool:
    return plan.pre_demo_key is not None and plan.settings["explore"].get("strategy") == "auto"


def _auto_choices(store: store_io.CellStore, plans: list[grid.CellPlan]) -> dict[str, list[str]]:
    """What each stored BCO(0) cell's auto exploration chose, by its pre-demonstration key."""
    chosen = {}
    for plan in plans:
        path = store.path(plan.cell.domain, plan.key)
        if _is_auto(plan) and plan.cell.method == grid.BCO0 and path.is_file():
            row = json.loads(path.read_text())["row"]
            chosen[str(plan.pre_demo_key)] = row["exploration_chosen"]
    return chosen


def _choice_now(plan: grid.CellPlan, demos: Demos) -> list[str]:
    """What the current code's auto exploration chooses with the cell's settings and demos."""
    s = plan.settings
    transitions = explore(
        EnvSpec(s["env_id"], s["env_kwargs"]),
        ExploreSettings(**s["explore"]),
        demos=demos.first_episodes(s["demos_used"]),
        agent_features=s["inverse_model"]["agent_features"],
        workers=2,
    )
    return list(transitions.meta["chosen"])


if __name__ == "__main__":
    main()
