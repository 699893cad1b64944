"""Same seed and params give the same artifact bytes; worker count does not change results."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import pytest

from bco import io
from bco.envs import EnvSpec
from bco.rollout import run_episodes
from bco.stages.explore import ExploreSettings, explore
from bco.stages.inverse_model import fit_inverse_model

from .conftest import CARTPOLE_EXPERT, FAST_TRAIN, LINEAR


def test_exploration_bytes_repeat(tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    io.write_transitions(
        a, explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=4500, seed=7))
    )
    io.write_transitions(
        b, explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=4500, seed=7))
    )
    assert a.read_bytes() == b.read_bytes()
    c = tmp_path / "c.parquet"
    io.write_transitions(
        c, explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=4500, seed=8))
    )
    assert c.read_bytes() != a.read_bytes()


def test_exploration_independent_of_workers():
    one = explore(
        EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=4500, seed=7), workers=1
    )
    two = explore(
        EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=4500, seed=7), workers=2
    )
    assert (one.obs == two.obs).all() and (one.actions == two.actions).all()


def test_inverse_model_bytes_repeat(cartpole_run, tmp_path):
    t = io.read_transitions(cartpole_run.exploration)
    paths = []
    for name in ("m1", "m2"):
        model, _ = fit_inverse_model(t, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=3)
        model.info.pop("versions", None)
        paths.append(tmp_path / f"{name}.safetensors")
        io.write_model(paths[-1], model)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_evaluation_repeats_and_ignores_workers(cartpole_run):
    expert = io.read_model(cartpole_run.expert_summary.parent / "policy.safetensors")
    a = run_episodes(expert.env, None, 12, seed=4, deterministic=False, workers=1)
    b = run_episodes(expert.env, None, 12, seed=4, deterministic=False, workers=2)
    assert [e.total_return for e in a] == [e.total_return for e in b]


_POLICY_OUTPUTS = """
import hashlib, numpy as np
from bco.envs import EnvSpec
from bco.models import INPUT_STATE, ROLE_POLICY, Architecture, Model
env = EnvSpec("Pendulum-v1").describe()
rng = np.random.default_rng(0)
shapes = [(256, 3), (256, 256), (1, 256)]
layers = [(rng.standard_normal(s).astype(np.float32), np.zeros(s[0], np.float32)) for s in shapes]
model = Model(ROLE_POLICY, env, Architecture((256, 256), "tanh"), INPUT_STATE, (0, 1, 2),
              np.zeros(3, np.float32), np.ones(3, np.float32), layers, np.zeros(1, np.float32))
from bco.threads import fixed_threads
with fixed_threads():  # as the bco command and its workers compute
    out = model.forward(rng.standard_normal((500, 3)).astype(np.float32))
print(hashlib.sha256(out.tobytes()).hexdigest())
"""


def test_model_outputs_do_not_depend_on_the_blas_thread_count():
    """With one BLAS thread per core, products this size differ in their last bits between 1
    and 4 threads on most CPUs; bco fixes the count where it computes (bco.threads), so the
    bits are the same."""
    digests = set()
    for threads in ("1", "4"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        run = subprocess.run(
            [sys.executable, "-c", _POLICY_OUTPUTS], env=env, capture_output=True, text=True
        )
        assert run.returncode == 0, run.stderr
        digests.add(run.stdout.strip())
    assert len(digests) == 1
    assert len(hashlib.sha256().hexdigest()) == len(digests.pop())


def _bco0_files(folder, demos, cpus: set[int], workers: str) -> dict[str, str]:
    """BCO(0) on CartPole through the commands (in-process, as the console script runs them),
    on `cpus` only: the sha256 of its inverse model, policy, returns and evaluation metrics."""
    from bco.cli import main

    f = folder
    steps = [
        ["explore", "--steps", "3000", "--strategy", "fixed", "--workers", workers,
         "--out", f / "exploration.parquet"],
        ["fit-inverse-model", "--transitions", f / "exploration.parquet", "--hidden", "64,64",
         "--batch-size", "256", "--max-epochs", "15", "--patience", "15"],
        ["infer-demo-actions", "--demos", demos, "--model", f / "inverse_model.safetensors",
         "--out", f / "inferred_actions.parquet"],
        ["behavioral-clone", "--inferred", f / "inferred_actions.parquet", "--hidden", "64,64",
         "--batch-size", "256", "--max-epochs", "15", "--patience", "15"],
        ["evaluate", "--policy", f / "policy.safetensors", "--episodes", "20",
         "--workers", workers, "--expert-summary", CARTPOLE_EXPERT / "expert.json"],
    ]  # fmt: skip
    available = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)  # the commands' worker processes inherit it
    try:
        for args in steps:
            main([str(a) for a in args])
    finally:
        os.sched_setaffinity(0, available)
    outputs = ["inverse_model.safetensors", "policy.safetensors", "returns.parquet",
               "metrics/evaluate.json"]  # fmt: skip
    return {name: hashlib.sha256((f / name).read_bytes()).hexdigest() for name in outputs}


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs 2 cores")
def test_one_or_two_cores_and_workers_give_the_same_bytes(cartpole_run, tmp_path):
    """The inverse model, policy and evaluation of one domain on one core with one worker, and
    on two cores with two: the commands compute on fixed threads, and rollouts in shards whose
    seeds do not depend on the worker count."""
    (tmp_path / "one").mkdir(), (tmp_path / "two").mkdir()
    first, second = sorted(os.sched_getaffinity(0))[:2]
    one = _bco0_files(tmp_path / "one", cartpole_run.demos, {first}, "1")
    two = _bco0_files(tmp_path / "two", cartpole_run.demos, {first, second}, "2")
    assert one == two
