"""Probe: beta-NLL (Seitzer et al., ICLR 2022) for the input-std inverse model.

Each sample's Gaussian NLL is weighted by its predicted variance to the power beta (not
differentiated, normalised to mean 1 per batch so early stopping sees the usual scale). This
is a probe, not a setting: it patches the trainer's loss for its own process only. Per seed it
prints (mean absolute error of the labels, Spearman of predicted std with error) for the
pipeline's model (b0.0) and for each beta, on the first 10 demos. Example:
    python scripts/beta_nll_probe.py reacher 0,1,2,3,4,5,6,7,8,9 0,0.5
"""

import json
import math
import sys

import numpy as np
import torch

from bco import io, training
from bco.analysis.audit import spearman
from bco.io.config import settings_for
from bco.models import Architecture, TrainConfig
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.sweeps.cells import pre_demo

BETA = [0.0]
orig = training._TorchMlp.nll


def nll(self, x, y):
    out = self.net(x)
    if not self.gaussian or not self.std_from_input or BETA[0] == 0:
        return orig(self, x, y)
    out, log_std = out[:, : self.out_dim], out[:, self.out_dim :]
    log_std = log_std.clamp(training.LOG_STD_MIN, training.LOG_STD_MAX)
    var = torch.exp(2 * log_std)
    per_dim = 0.5 * ((y - out) ** 2 / var + 2 * log_std + math.log(2 * math.pi))
    w = var.detach() ** BETA[0]
    return (per_dim * w / w.mean()).sum(dim=-1)


training._TorchMlp.nll = nll

torch.set_num_threads(1)
domain = sys.argv[1]
seeds = [int(s) for s in sys.argv[2].split(",")]
betas = [float(b) for b in sys.argv[3].split(",")]
d = settings_for("params.yaml", domain)
demos = io.read_demos(f"data/{domain}/demos.parquet").first_episodes(10)
w = io.read_demo_actions(f"data/{domain}/demo_actions.withheld.parquet")
truth_by = {
    (int(e), int(f)): a for e, f, a in zip(w.episode_index, w.frame_index, w.actions, strict=True)
}
for seed in seeds:
    BETA[0] = 0.0  # the pipeline's model: plain NLL
    pre = pre_demo(
        {
            "env_id": d.env_id,
            "env_kwargs": d.env_kwargs,
            "explore": {**d.explore.model_dump(), "seed": seed},
            "inverse_model": {**d.inverse_model.model_dump(), "seed": seed},
        }
    )
    row = {"seed": seed}
    for beta in betas:
        BETA[0] = beta
        if beta == 0:
            m = pre.inverse_model
        else:
            m, _ = fit_inverse_model(
                pre.transitions,
                pre.inverse_model.input_indices,
                arch=Architecture.of(d.inverse_model),
                config=TrainConfig.of(d.inverse_model),
                seed=seed,
            )
        x = infer_demo_actions(demos, m, model_sha256="")
        truth = np.stack(
            [
                truth_by[(int(e), int(f))]
                for e, f in zip(x.episode_index, x.frame_index, strict=True)
            ]
        )
        span = np.asarray(pre.transitions.env.action_space.high) - np.asarray(
            pre.transitions.env.action_space.low
        )
        err = np.abs(x.actions - truth).mean(axis=1)
        row[f"b{beta}"] = (
            round(float(err.mean()), 5),
            round(spearman((x.std / span).mean(axis=1), err), 3),
        )
    print(json.dumps(row), flush=True)
