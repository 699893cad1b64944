"""Schemas round-trip; bad inputs are refused with one line and a non-zero exit."""

from __future__ import annotations

import pickle

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bco import io
from bco.envs import EnvSpec
from bco.errors import BcoError
from bco.models import INPUT_TRANSITION, Architecture, Model
from bco.settings import DemosSettings
from bco.stages.demos import record_demos
from bco.stages.evaluate import EvaluateSettings, evaluate
from bco.stages.explore import ExploreSettings, explore
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model
from bco.types import IterationRecord

from .conftest import FAST_TRAIN, LINEAR, REPO


def test_transitions_round_trip(tmp_path):
    t = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=300, seed=3))
    path = tmp_path / "t.parquet"
    io.write_transitions(path, t)
    back = io.read_transitions(path)
    assert len(back) == 300
    for name in ("obs", "actions", "next_obs", "rewards", "terminated", "truncated"):
        np.testing.assert_array_equal(getattr(back, name), getattr(t, name))
    assert back.policy == ["random"] * 300
    assert back.env == t.env
    assert back.meta["seed"] == 3
    cols = pq.read_schema(path).names
    assert {"episode_index", "frame_index", "observation.state", "next.observation.state"} <= set(
        cols
    )


def test_continuous_actions_round_trip(tmp_path):
    t = explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=250, seed=1))
    path = tmp_path / "p.parquet"
    io.write_transitions(path, t)
    back = io.read_transitions(path)
    assert back.actions.shape == (250, 1)
    np.testing.assert_array_equal(back.actions, t.actions)


def _assert_same(back, original, names):
    for name in names:
        np.testing.assert_array_equal(getattr(back, name), getattr(original, name), err_msg=name)


def test_demos_and_withheld_actions_round_trip(tmp_path):
    expert = io.read_model(REPO / "data/experts/cartpole/policy.safetensors")
    demos, actions = record_demos(expert, DemosSettings(episodes=2, seed=3, max_transitions=30))
    io.write_demos(tmp_path / "d.parquet", demos)
    io.write_demo_actions(tmp_path / "a.parquet", actions)
    back = io.read_demos(tmp_path / "d.parquet")
    _assert_same(back, demos, ["episode_index", "frame_index", "obs", "terminated", "truncated"])
    assert back.env == demos.env and back.meta["expert_mean_return"] == 500.0
    true = io.read_demo_actions(tmp_path / "a.parquet")
    _assert_same(true, actions, ["episode_index", "frame_index", "actions"])
    assert len(back.transition_rows()[0]) == len(true.actions) == 60  # one action per transition
    assert back.truncated.sum() == 2 and not back.terminated.any()  # cut at 30, not ended


def test_audit_returns_and_iterations_round_trip(cartpole_run, tmp_path):
    exploration = io.read_transitions(cartpole_run.exploration)
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    inferred = infer_demo_actions(io.read_demos(cartpole_run.demos), idm, model_sha256="abc")
    io.write_inferred(tmp_path / "i.parquet", inferred)
    back = io.read_inferred(tmp_path / "i.parquet")
    names = ["episode_index", "frame_index", "obs", "next_obs", "actions", "probs", "confidence"]
    _assert_same(back, inferred, names)
    assert back.std is None and (back.model_sha256, back.bco_iteration) == ("abc", 0)

    table, _ = evaluate(_expert(cartpole_run), EvaluateSettings(episodes=3, seed=11), None)
    io.write_returns(tmp_path / "r.parquet", table)
    _assert_same(io.read_returns(tmp_path / "r.parquet"), table, ["seeds", "returns", "lengths"])

    rows = [IterationRecord(i, 10 * i, 1000 + 10 * i, 1.5, 0.1, 0.5 + i / 10, -0.2, 0.05, 40 * i)
            for i in range(3)]  # fmt: skip
    io.write_iterations(tmp_path / "it.parquet", exploration.env, rows, {"alpha": 0.01})
    assert io.read_iterations(tmp_path / "it.parquet") == rows


def _expert(run):
    return io.read_model(run.expert_summary.parent / "policy.safetensors")


def test_model_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    env = EnvSpec("CartPole-v1").describe()
    m = Model(
        role="inverse_model",
        env=env,
        architecture=Architecture((8,), "leaky_relu"),
        input_kind=INPUT_TRANSITION,
        input_indices=(0, 1, 2, 3),
        input_mean=rng.normal(size=8).astype(np.float32),
        input_std=np.ones(8, np.float32),
        layers=[
            (rng.normal(size=(8, 8)).astype(np.float32), np.zeros(8, np.float32)),
            (rng.normal(size=(2, 8)).astype(np.float32), np.zeros(2, np.float32)),
        ],
        info={"note": "x"},
    )
    path = tmp_path / "m.safetensors"
    io.write_model(path, m)
    back = io.read_model(path, role="inverse_model")
    x = rng.normal(size=(5, 8)).astype(np.float32)
    np.testing.assert_array_equal(back.forward(x), m.forward(x))
    assert back.info == {"note": "x"}
    with pytest.raises(BcoError, match="expected a policy"):
        io.read_model(path, role="policy")


def test_pickle_is_refused_without_running(tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    path = tmp_path / "model.safetensors"
    path.write_bytes(pickle.dumps(Evil()))
    with pytest.raises(BcoError, match="not a bco model"):
        io.read_model(path)
    assert not marker.exists()


def test_failed_write_leaves_no_partial_file(tmp_path):
    path = tmp_path / "out.json"
    with pytest.raises(RuntimeError), io.atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- through the CLI


def test_nan_in_transitions_refused(cli, tmp_path):
    t = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=200, seed=0))
    t.obs[17, 2] = np.nan
    bad = tmp_path / "nan.parquet"
    io.write_transitions(bad, t)
    r = cli("fit-inverse-model", "--transitions", str(bad), "--out", str(tmp_path / "m.st"))
    assert r.code == 2
    assert r.err.count("\n") == 1 and "NaN" in r.err and "row 17" in r.err
    assert "Traceback" not in r.err
    assert not (tmp_path / "m.st").exists()


def test_wrong_schema_refused(cli, cartpole_run, tmp_path):
    # Demos where an exploration file is expected.
    r = cli(
        "fit-inverse-model", "--transitions", str(cartpole_run.demos), "--out", str(tmp_path / "m")
    )
    assert r.code == 2
    assert "expected a transitions file" in r.err and r.err.count("\n") == 1


def test_foreign_parquet_refused(cli, tmp_path):
    path = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"x": [1, 2, 3]}), path)
    r = cli("infer-demo-actions", "--demos", str(path), "--model", str(path))
    assert r.code == 2 and "not a bco artifact" in r.err


def test_wrong_observation_size_refused(cli, tmp_path):
    t = explore(EnvSpec("CartPole-v1"), ExploreSettings(strategy="fixed", steps=200, seed=0))
    # A file that claims CartPole (4-dim) but holds 3-dim states.
    table = pq.read_table(_write(tmp_path / "ok.parquet", t))
    idx = table.schema.get_field_index("observation.state")
    short = pa.FixedSizeListArray.from_arrays(pa.array(t.obs[:, :3].reshape(-1)), 3)
    table = table.set_column(idx, "observation.state", short)
    bad = tmp_path / "short.parquet"
    pq.write_table(table, bad)
    r = cli("fit-inverse-model", "--transitions", str(bad))
    assert r.code == 2 and "has 3 values per row" in r.err and "needs 4" in r.err


def _write(path, t):
    io.write_transitions(path, t)
    return path


def test_missing_file_refused(cli, tmp_path):
    r = cli("behavioral-clone", "--inferred", str(tmp_path / "nope.parquet"))
    assert r.code == 2 and "file not found" in r.err


def test_unknown_environment_refused(cli, tmp_path):
    r = cli("explore", "--env", "NoSuchEnv-v9", "--out", str(tmp_path / "x.parquet"))
    assert r.code == 2 and "unknown environment 'NoSuchEnv-v9'" in r.err
    assert not (tmp_path / "x.parquet").exists()


def test_model_for_other_env_refused(cli, cartpole_run, tmp_path):
    pend = _write(
        tmp_path / "pend.parquet",
        explore(EnvSpec("Pendulum-v1"), ExploreSettings(strategy="fixed", steps=200, seed=0)),
    )
    model = tmp_path / "pend_idm.safetensors"
    r = cli(
        "fit-inverse-model",
        "--transitions",
        str(pend),
        "--hidden",
        "8",
        "--max-epochs",
        "5",
        "--out",
        str(model),
    )
    assert r.code == 0, r.err
    out = tmp_path / "inferred.parquet"
    r = cli(
        "infer-demo-actions",
        "--demos",
        str(cartpole_run.demos),
        "--model",
        str(model),
        "--out",
        str(out),
    )
    assert r.code == 2
    assert "does not fit" in r.err and "Pendulum-v1 vs CartPole-v1" in r.err
    assert not out.exists()
