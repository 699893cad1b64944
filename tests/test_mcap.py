"""MCAP out (for Foxglove) and in (state-only demos recorded elsewhere)."""

from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader

from bco import io


def _summary(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = {
            c.topic: summary.statistics.channel_message_counts[c.id]
            for c in summary.channels.values()
        }
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        first = {}
        for _, channel, message in reader.iter_messages():
            first.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return counts, schemas, first


def test_demos_round_trip_through_mcap(cli, cartpole_run, tmp_path):
    mcap = tmp_path / "demos.mcap"
    assert cli("export", str(cartpole_run.demos), "--out", str(mcap)).code == 0
    r = cli(
        "demos", "import", str(mcap), "--env", "CartPole-v1", "--out", str(tmp_path / "d.parquet")
    )
    assert r.code == 0, r.err
    before, after = (
        io.read_demos(cartpole_run.demos),
        io.read_demos(tmp_path / "d.parquet"),
    )
    np.testing.assert_array_equal(before.obs, after.obs)
    np.testing.assert_array_equal(before.episode_index, after.episode_index)
    np.testing.assert_array_equal(before.frame_index, after.frame_index)

    counts, schemas, _ = _summary(mcap)
    assert counts == {"/state": len(before.obs)} and schemas == {"bco.State": "jsonschema"}


def test_episodes_split_by_time_gaps_without_an_episode_field(cli, cartpole_run, tmp_path):
    mcap = tmp_path / "exploration.mcap"
    assert cli("export", str(cartpole_run.exploration), "--out", str(mcap)).code == 0
    counts, _, _ = _summary(mcap)
    n = len(io.read_transitions(cartpole_run.exploration))
    assert counts == {"/state": n, "/action": n, "/reward": n}
    r = cli("demos", "import", str(mcap), "--env", "CartPole-v1", "--episode-field", "",
            "--split-gap", "0.03", "--out", str(tmp_path / "d.parquet"))  # fmt: skip
    assert r.code == 0, r.err
    original = io.read_transitions(cartpole_run.exploration)
    imported = io.read_demos(tmp_path / "d.parquet")
    assert imported.n_episodes == len(np.unique(original.episode_index))
    np.testing.assert_array_equal(imported.obs, original.obs)


def test_evaluation_episodes_as_mcap(cli, cartpole_run, tmp_path):
    policy = tmp_path / "expert.safetensors"
    policy.write_bytes((cartpole_run.expert_summary.parent / "policy.safetensors").read_bytes())
    mcap = tmp_path / "eval.mcap"
    r = cli("evaluate", "--policy", str(policy), "--episodes", "2", "--workers", "1",
            "--expert-summary", str(cartpole_run.expert_summary),
            "--out", str(tmp_path / "r.parquet"), "--metrics-out", str(tmp_path / "m.json"),
            "--mcap-out", str(mcap))  # fmt: skip
    assert r.code == 0, r.err
    lengths = io.read_returns(tmp_path / "r.parquet").lengths
    counts, schemas, messages = _summary(mcap)
    assert counts == {"/state": int(lengths.sum()) + 2, "/action": int(lengths.sum()),
                      "/reward": int(lengths.sum())}  # fmt: skip
    assert set(schemas.values()) == {"jsonschema"}
    dt_ns = 0.02 * 1e9  # CartPole's tau
    times = [t for t, _ in messages["/state"][:5]]
    assert times == [round(i * dt_ns) for i in range(5)]
    assert messages["/reward"][0][1] == {"episode": 0, "frame": 0, "reward": 1.0}


def test_bad_imports_are_one_line_errors(cli, cartpole_run, tmp_path):
    mcap = tmp_path / "demos.mcap"
    cli("export", str(cartpole_run.demos), "--out", str(mcap))
    out = tmp_path / "d.parquet"
    r = cli("demos", "import", str(mcap), "--env", "MountainCar-v0", "--out", str(out))
    assert r.code == 2 and "give a 4-dim state, MountainCar-v0 observes 2" in r.err
    r = cli(
        "demos", "import", str(mcap), "--env", "CartPole-v1", "--topic", "/x", "--out", str(out)
    )
    assert r.code == 2 and "no messages on topic '/x'" in r.err
    r = cli(
        "demos", "import", str(mcap), "--env", "CartPole-v1", "--fields", "pos", "--out", str(out)
    )
    assert r.code == 2 and "no field 'pos'" in r.err
    r = cli("demos", "import", str(cartpole_run.demos), "--env", "CartPole-v1", "--out", str(out))
    assert r.code == 2 and "not a readable MCAP file" in r.err
    assert not out.exists() and "Traceback" not in r.err
