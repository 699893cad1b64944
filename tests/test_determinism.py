"""Same seed and params give the same artifact bytes; worker count does not change results."""

from __future__ import annotations

from bco import io
from bco.envs import EnvSpec
from bco.rollout import run_episodes
from bco.stages.explore import ExploreSettings, explore
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


def test_exploration_bytes_repeat(tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    io.write_transitions(a, explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=4500, seed=7)))
    io.write_transitions(b, explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=4500, seed=7)))
    assert a.read_bytes() == b.read_bytes()
    c = tmp_path / "c.parquet"
    io.write_transitions(c, explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=4500, seed=8)))
    assert c.read_bytes() != a.read_bytes()


def test_exploration_independent_of_workers():
    one = explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=4500, seed=7), workers=1)
    two = explore(EnvSpec("CartPole-v1"), ExploreSettings(steps=4500, seed=7), workers=2)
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
