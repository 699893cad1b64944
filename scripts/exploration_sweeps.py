"""Seed sweeps of BCO(0) under exploration and inverse-model variants.

Each variant is params.yaml with keys of the swept domains' own blocks changed (explore's
strategy, action_repeat, noise_exponent and min_amplitude, inverse_model's ensemble, policy's
val_fraction, hidden and ensemble), written to <out>/<variant>/<domain>.json. The grid is
paper/params.yaml's study with its `sweep:` block replaced by `--domains` x `--methods` (bco0,
and bc) at `--demos` demos and `--seeds` seeds. The cells run through `bco sweep` (Ray) inside a
network namespace of their own (these machines: loopback only).
Example:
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
FIXED = {"strategy": "fixed"}  # the random policy the other keys describe
VARIANTS = {  # section -> keys written into the swept domains' own blocks
    "defaults": {},  # params.yaml as it stands
    "uniform": {"explore": {**FIXED, "action_repeat": 1, "noise_exponent": 0.0}},  # the paper's
    "repeat4": {"explore": {**FIXED, "action_repeat": 4, "noise_exponent": 0.0}},
    "repeat8": {"explore": {**FIXED, "action_repeat": 8, "noise_exponent": 0.0}},
    "pink": {"explore": {**FIXED, "action_repeat": 1, "noise_exponent": 1.0}},
    "red": {"explore": {**FIXED, "action_repeat": 1, "noise_exponent": 2.0}},
    # each episode's amplitude from U(0, 1)
    "amplitude": {"explore": {**FIXED, "min_amplitude": 0.0}},
    "auto": {"explore": {"strategy": "auto"}},  # chosen by the demos' coverage
    # auto with probes of up to 25 episodes: binds only where 10 episodes are less than a
    # candidate's share of the probes (Ant: 25,000 steps a candidate instead of 10,000)
    "auto_probe25": {"explore": {"strategy": "auto", "probe_episodes": 25}},
    "ensemble5": {"inverse_model": {"ensemble": 5}},  # the domain's own exploration
    "ensemble10": {"inverse_model": {"ensemble": 10}},
    # Inverse-model variants: less held out for early stopping (more to learn from).
    "idmval10": {"inverse_model": {"val_fraction": 0.1}},
    "idmval10ensemble5": {"inverse_model": {"val_fraction": 0.1, "ensemble": 5}},
    # Acrobot's inverse model before the forward form: the defaults' direct classifier.
    "direct": {
        "inverse_model": {
            "form": "direct",
            "prior": "uniform",
            "hidden": "100,100",
            "lr_schedule": "constant",
            "max_epochs": 1000,
            "patience": 30,
        }
    },
    # Acrobot's forward model before its prior was fitted to the demos: a uniform prior.
    "forward-uniform": {"inverse_model": {"prior": "uniform"}},
    # Acrobot's inverse model on another domain: forward, its prior fitted to the demos.
    "forward-prior": {
        "inverse_model": {
            "form": "forward",
            "prior": "demos",
            "hidden": "256,256",
            "lr_schedule": "cosine",
            "max_epochs": 300,
            "patience": 300,
        }
    },
    # A fixed schedule instead of early stopping at a constant rate (Reacher: issue 35).
    "idmcosine150": {
        "inverse_model": {"lr_schedule": "cosine", "max_epochs": 150, "patience": 150}
    },
    # Cloning variants (the domain's own exploration): less held out, a wider policy.
    "val15": {"policy": {"val_fraction": 0.15}},
    "wide64": {"policy": {"hidden": "64,64"}},
    "val15wide64": {"policy": {"val_fraction": 0.15, "hidden": "64,64"}},
    "policy5": {"policy": {"ensemble": 5}},  # five cloned policies acting by their mean
    # CartPole's linear policy runs to its epoch cap (issue 35): fewer, larger or annealed steps.
    "policycosine100": {"policy": {"lr_schedule": "cosine", "max_epochs": 100, "patience": 100}},
    "policy256": {"policy": {"batch_size": 256, "lr": 0.04}},
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="mountaincar")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--methods", default="bco0", help="bco0, or bco0,bc")
    parser.add_argument("--out", type=Path, default=REPO / "reports" / "exploration")
    parser.add_argument("--root", type=Path, default=REPO, help="the project: params, data")
    args = parser.parse_args(argv)
    root = args.root
    domains = args.domains.split(",")
    study = yaml.safe_load((root / "paper" / "params.yaml").read_text())
    study["sweep"] = {
        "seeds": args.seeds,
        "domains": {d: {m: [args.demos] for m in args.methods.split(",")} for d in domains},
    }
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "study.yaml").write_text(yaml.safe_dump(study, sort_keys=False))
        for name in args.variants.split(","):
            params = yaml.safe_load((root / "params.yaml").read_text())
            for domain in domains:
                block = params["domains"][domain]
                for section, values in VARIANTS[name].items():
                    block[section] = {**block.get(section, {}), **values}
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
                str(root / "data"),
                "--out",
                str(sweep),
                "--domains",
                args.domains,
                "--methods",
                args.methods,
            ]
            namespaced = ["unshare", "-n", "sh", "-c", 'ip link set lo up; exec "$@"', "sh", *cmd]
            subprocess.run(namespaced, check=True)
            (args.out / name).mkdir(parents=True, exist_ok=True)
            for domain in domains:
                shutil.copy(sweep / f"{domain}.json", args.out / name / f"{domain}.json")


if __name__ == "__main__":
    sys.exit(main())
