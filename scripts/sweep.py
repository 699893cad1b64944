"""Seed x demo-count sweeps through DVC's experiment queue, aggregated into data/sweeps/.

    python scripts/sweep.py queue mountaincar --seeds 0-4 --demos 1,4,7,10 --methods bco0,bc
    dvc queue start -j 2            # two workers; `dvc queue status` to follow
    python scripts/sweep.py collect mountaincar cartpole
    bco report --out-dir reports    # mean and standard error over seeds, figures

Each queued experiment sets one seed and `demos.used` with `-S` and reproduces only the named
methods' evaluation stages (and what they need), in its own temporary workspace. The keys it
sets are a domain's own, so the dvc.yaml files generated for those params (`bco generate-dvc`)
are queued with it (DVC queues the workspace as it is); the committed ones are put back after.
`collect` reads every finished sweep experiment from `dvc exp show --json --all-commits` and
writes one row per (method, seed, demo count) to data/sweeps/<domain>.json, replacing older rows
for the same cell. Written by hand because DVC queues and shows experiments but does not
aggregate them.
"""

from __future__ import annotations

import argparse
import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from bco import config, methods, pipelines

REPO = Path(__file__).resolve().parents[1]
PREFIX = "sweep"

METHODS = methods.EVALUATED  # name -> evaluation stage, seed params, metrics files


def _range(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def _name(domain: str, names: list[str], seed: int, demos: int) -> str:
    return f"{PREFIX}-{domain}-{'+'.join(names)}-s{seed}-d{demos}"


def _target(method: methods.Method, domain: str) -> str:
    stage = f"{method.evaluation_stage}@{domain}"
    return f"{pipelines.STUDY_FILE}:{stage}" if method.adversarial else stage


def _key(method: methods.Method, param: str, domain: str) -> tuple[str, str]:
    """(params file, dotted key) of a method's seed param for one domain."""
    if method.adversarial:  # paper/params.yaml: adversarial.domains.<d>.<key>
        return pipelines.STUDY_PARAMS, f"adversarial.domains.{domain}.{param.split('.')[-1]}"
    return pipelines.ROOT_PARAMS, f"domains.{domain}.{param}"


def _set(tree: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    for part in parents:
        tree = tree.setdefault(part, {})
    tree[last] = value


def queue(domain: str, seeds: list[int], demos: list[int], names: list[str]) -> None:
    unknown = [m for m in names if m not in METHODS]
    if unknown:
        sys.exit(f"error: unknown methods {unknown}; choose from {sorted(METHODS)}")
    targets = [_target(METHODS[m], domain) for m in names]
    keys = sorted({_key(METHODS[m], p, domain) for m in names for p in METHODS[m].seed_params})
    files = {f: REPO / f for f in (pipelines.ROOT_FILE, pipelines.STUDY_FILE)}
    committed = {name: path.read_text() for name, path in files.items()}
    try:
        for seed in seeds:
            for n in demos:
                sets = [(f, k, seed) for f, k in keys]
                sets.append((pipelines.ROOT_PARAMS, f"domains.{domain}.demos.used", n))
                _queue_cell(_name(domain, names, seed, n), sets, targets, files)
    finally:
        for name, path in files.items():
            path.write_text(committed[name])


def _queue_cell(
    name: str, sets: list[tuple[str, str, int]], targets: list[str], files: dict[str, Path]
) -> None:
    """One experiment: its params set with -S, its dvc.yaml files generated for them."""
    trees = {
        pipelines.ROOT_PARAMS: copy.deepcopy(config.load_params(REPO / pipelines.ROOT_PARAMS)),
        pipelines.STUDY_PARAMS: copy.deepcopy(config.load_study(REPO / pipelines.STUDY_PARAMS)),
    }
    cmd = ["dvc", "exp", "run", "--queue", "-n", name]
    for file, key, value in sets:
        _set(trees[file], key, value)
        cmd += ["-S", f"{file}:{key}={value}"]
    texts = pipelines.generated(trees[pipelines.ROOT_PARAMS], trees[pipelines.STUDY_PARAMS])
    for file, text in texts.items():
        files[file].write_text(text)
    subprocess.run(cmd + targets, cwd=REPO, check=True)


def _experiments() -> list[dict[str, Any]]:
    shown = subprocess.run(
        ["dvc", "exp", "show", "--json", "--all-commits"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    revs = []
    for commit in json.loads(shown):
        for exp in commit.get("experiments") or []:
            # A queued or running experiment shows its workspace's metrics, i.e. the baseline's
            # for stages it has not reached yet: only finished ones count.
            state = (exp.get("executor") or {}).get("state")
            if state not in (None, "success"):
                continue
            for rev in exp.get("revs") or []:
                if rev.get("name") and rev.get("data"):
                    revs.append(rev)
    return revs


def collect(domain: str, experiments: list[dict[str, Any]]) -> Path:
    out = REPO / "data" / "sweeps" / f"{domain}.json"
    rows: dict[tuple[str, int, int], dict[str, Any]] = {}
    if out.is_file():
        for r in json.loads(out.read_text())["runs"]:
            rows[(r["method"], r["seed"], r["demos"])] = r
    found = 0
    for rev in experiments:
        name = rev["name"]
        if not name.startswith(f"{PREFIX}-{domain}-"):
            continue
        names = name.split("-")[2].split("+")
        files = rev["data"]["params"]
        params = config.merged_domains(files[pipelines.ROOT_PARAMS]["data"])[domain]
        study = files.get(pipelines.STUDY_PARAMS, {}).get("data")
        if study:
            params["adversarial"] = config.merged_domains(study, "adversarial").get(domain, {})
        metrics = {k.removeprefix("../"): v for k, v in (rev["data"].get("metrics") or {}).items()}
        demos = int(params["demos"]["used"])
        for method in names:
            m = METHODS[method]
            seed_keys, final_file, train_file = (
                m.seed_params,
                m.evaluation_metrics,
                m.training_metrics,
            )
            final = metrics.get(f"data/{domain}/metrics/{final_file}", {}).get("data")
            if not final or final.get("normalized_score") is None:
                continue
            train = metrics.get(f"data/{domain}/metrics/{train_file}", {}).get("data") or {}
            section, key = seed_keys[-1].split(".")
            seed = int(params[section][key])
            pre = int(train.get("transitions", 0)) if method == "bco0" else 0
            rows[(method, seed, demos)] = {
                "method": method,
                "seed": seed,
                "demos": demos,
                "normalized_score": float(final["normalized_score"]),
                "mean_return": float(final["mean_return"]),
                "stderr_return": float(final["stderr_return"]),
                "episodes": int(final["episodes"]),
                "pre_demo_interactions": pre,
                "post_demo_interactions": int(train.get("post_demo_interactions", 0)),
                "experiment": name,
                "experiment_rev": rev["rev"],
            }
            found += 1
    if not found:
        print(f"warning: no finished sweep experiments for {domain} (see `dvc queue status`)")
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    ordered = [rows[k] for k in sorted(rows)]
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps({"domain": domain, "runs": ordered}, indent=2) + "\n")
    tmp.replace(out)
    print(f"{found} runs from experiments, {len(ordered)} in {out.relative_to(REPO)}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    q = sub.add_parser("queue", help="queue one experiment per seed x demo count")
    q.add_argument("domain")
    q.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,3,7")
    q.add_argument("--demos", default="10", help="demo counts, e.g. 1,4,7,10")
    q.add_argument("--methods", default="bco0,bc", help=f"of {','.join(METHODS)}")
    c = sub.add_parser("collect", help="aggregate finished experiments into data/sweeps/")
    c.add_argument("domains", nargs="+")
    args = parser.parse_args()
    if args.command == "queue":
        queue(args.domain, _range(args.seeds), _range(args.demos), args.methods.split(","))
    else:
        experiments = _experiments()  # one `dvc exp show` (slow: minutes) for every domain
        for domain in args.domains:
            collect(domain, experiments)


if __name__ == "__main__":
    main()
