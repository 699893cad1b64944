"""Seed sweeps of BCO(0) under exploration variants (reports/exploration/<variant>/<domain>.json).

Each variant is params.yaml with `defaults.explore` changed (action_repeat, noise_exponent); the
grid is paper/params.yaml's study with its `sweep:` block replaced by `--domains` x BCO(0) at
`--demos` demos and `--seeds` seeds. The cells run through `bco sweep` (Ray) inside a network
namespace of their own (these machines: loopback only). Example:
    python scripts/exploration_sweeps.py --domains mountaincar --variants uniform,pink
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
VARIANTS = {
    "uniform": {"action_repeat": 1, "noise_exponent": 0.0},  # the paper's exploration
    "repeat4": {"action_repeat": 4, "noise_exponent": 0.0},
    "repeat8": {"action_repeat": 8, "noise_exponent": 0.0},
    "pink": {"action_repeat": 1, "noise_exponent": 1.0},
    "red": {"action_repeat": 1, "noise_exponent": 2.0},
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="mountaincar")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--out", type=Path, default=REPO / "reports" / "exploration")
    args = parser.parse_args(argv)
    domains = args.domains.split(",")
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    study = yaml.safe_load((REPO / "paper" / "params.yaml").read_text())
    study["sweep"] = {"seeds": args.seeds, "domains": {d: {"bco0": [args.demos]} for d in domains}}
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "study.yaml").write_text(yaml.safe_dump(study, sort_keys=False))
        for name in args.variants.split(","):
            params["defaults"]["explore"].update(VARIANTS[name])
            variant = Path(tmp) / f"params_{name}.yaml"
            variant.write_text(yaml.safe_dump(params, sort_keys=False))
            sweep = Path(tmp) / name
            cmd = [
                shutil.which("bco") or "bco",
                "sweep",
                "--params",
                str(variant),
                "--study",
                str(Path(tmp) / "study.yaml"),
                "--data",
                str(REPO / "data"),
                "--out",
                str(sweep),
                "--domains",
                args.domains,
                "--methods",
                "bco0",
            ]
            namespaced = ["unshare", "-n", "sh", "-c", 'ip link set lo up; exec "$@"', "sh", *cmd]
            subprocess.run(namespaced, check=True)
            (args.out / name).mkdir(parents=True, exist_ok=True)
            for domain in domains:
                shutil.copy(sweep / f"{domain}.json", args.out / name / f"{domain}.json")


if __name__ == "__main__":
    sys.exit(main())
