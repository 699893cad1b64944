"""MCAP out (for Foxglove) and in (state-only demos recorded elsewhere)."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
from mcap.reader import make_reader

from bco import io
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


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
    original = io.read_transitions(cartpole_run.exploration)
    n, episodes = len(original), original.n_episodes
    # Every transition's state, and each episode's final state (which has no action).
    assert counts == {"/state": n + episodes, "/action": n, "/reward": n}
    r = cli("demos", "import", str(mcap), "--env", "CartPole-v1", "--episode-field", "",
            "--split-gap", "0.03", "--out", str(tmp_path / "d.parquet"))  # fmt: skip
    assert r.code == 0, r.err
    imported = io.read_demos(tmp_path / "d.parquet")
    assert imported.n_episodes == episodes
    for e in range(episodes):
        rows = original.episode_index == e
        states = np.concatenate([original.obs[rows], original.next_obs[rows][-1:]])
        np.testing.assert_array_equal(imported.obs[imported.episode_index == e], states)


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
    start = times[0]
    assert times == [start + round(i * dt_ns) for i in range(5)]
    assert messages["/reward"][0][1] == {"episode": 0, "frame": 0, "reward": 1.0}


def test_bad_imports_are_one_line_errors(cli, cartpole_run, tmp_path):
    mcap = tmp_path / "demos.mcap"
    cli("export", str(cartpole_run.demos), "--out", str(mcap))
    out = tmp_path / "d.parquet"
    r = cli("demos", "import", str(mcap), "--env", "MountainCar-v0", "--out", str(out))
    assert r.code == 2 and "have 4 features; MountainCar-v0 observes 2" in r.err
    r = cli(
        "demos", "import", str(mcap), "--env", "CartPole-v1", "--topic", "/x", "--out", str(out)
    )
    assert r.code == 2 and "no messages on topic '/x'" in r.err
    r = cli(
        "demos", "import", str(mcap), "--env", "CartPole-v1", "--fields", "pos", "--out", str(out)
    )
    assert r.code == 2 and "no field 'pos'" in r.err
    assert not out.exists() and "Traceback" not in r.err
    r = cli("demos", "import", str(cartpole_run.demos), "--env", "CartPole-v1", "--format", "mcap",
            "--out", str(out))  # fmt: skip
    assert r.code == 2 and "not a readable MCAP file" in r.err
    assert not out.exists() and "Traceback" not in r.err


def _records(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return header, summary, metadata


def test_messages_validate_against_their_schemas_and_an_empty_one_fails(
    cli, cartpole_run, tmp_path
):
    mcap = tmp_path / "exploration.mcap"
    assert cli("export", str(cartpole_run.exploration), "--out", str(mcap)).code == 0
    _, summary, _ = _records(mcap)
    schemas = {
        c.topic: json.loads(summary.schemas[c.schema_id].data) for c in summary.channels.values()
    }
    _, _, messages = _summary(mcap)
    for topic, logged in messages.items():
        validator = jsonschema.Draft202012Validator(schemas[topic])
        for _, message in logged[:50]:
            validator.validate(message)
        assert not validator.is_valid({}), topic
        assert not validator.is_valid({**logged[0][1], "frame": "x"}), topic


def test_a_log_starts_on_a_real_clock_and_names_no_path_of_this_machine(
    cli, cartpole_run, tmp_path, monkeypatch
):
    mcap = tmp_path / "demos.mcap"
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1767225600")  # 2026-01-01, for reproducible bytes
    assert cli("export", str(cartpole_run.demos), "--out", str(mcap)).code == 0
    header, summary, metadata = _records(mcap)
    assert header.profile == "bco"
    _, _, messages = _summary(mcap)
    assert messages["/state"][0][0] == 1767225600 * 10**9
    assert metadata["bco"]["recording_start_ns"] == str(1767225600 * 10**9)
    texts = [json.dumps(metadata)] + [json.dumps(c.metadata) for c in summary.channels.values()]
    for text in texts:
        assert str(tmp_path) not in text and str(cartpole_run.demos.parent) not in text
    assert metadata["bco"]["source"] == "demos.parquet"
    assert metadata["bco"]["source_sha256"] == io.file_sha256(cartpole_run.demos)
    again = tmp_path / "again.mcap"
    assert cli("export", str(cartpole_run.demos), "--out", str(again)).code == 0
    assert again.read_bytes() == mcap.read_bytes()


def test_an_audit_export_carries_the_inverse_models_confidence(cli, cartpole_run, tmp_path):
    exploration = io.read_transitions(cartpole_run.exploration)
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    audit = infer_demo_actions(io.read_demos(cartpole_run.demos), idm, model_sha256="x")
    inferred, mcap = tmp_path / "inferred.parquet", tmp_path / "audit.mcap"
    io.write_inferred(inferred, audit)
    assert cli("export", str(inferred), "--out", str(mcap)).code == 0
    _, _, messages = _summary(mcap)
    actions = [m for _, m in messages["/action"]]
    assert len(actions) == len(audit.actions)
    np.testing.assert_allclose([a["confidence"] for a in actions], audit.confidence, rtol=1e-6)
    np.testing.assert_allclose([a["probs"] for a in actions], audit.probs, rtol=1e-6)


def test_ros2_messages_import_by_their_fields(cli, tmp_path):
    """ROS 2 bags in MCAP carry CDR messages with ros2msg schemas (written here by the MCAP
    project's own mcap-ros2-support): the state from named fields, nested ones by dotted path,
    episodes split by gaps in log time."""
    import numpy as np
    from mcap_ros2.writer import Writer

    from bco import io

    definition = (
        "Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "================================================================================\n"
        "MSG: bco_test/Header\nuint32 seq\n"
    )
    states = np.random.default_rng(0).normal(size=(9, 4))
    path = tmp_path / "bag.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("bco_test/JointState", definition.replace(
            "Header header", "bco_test/Header header"))  # fmt: skip
        for i, s in enumerate(states):
            t = (i + (10 if i >= 5 else 0)) * 20_000_000  # a 0.2 s gap before the 6th state
            msg = {"header": {"seq": i}, "name": ["cart", "pole"],
                   "position": s[:2].tolist(), "velocity": s[2:].tolist()}  # fmt: skip
            writer.write_message("/joint_states", schema, msg, log_time=t, publish_time=t)
        writer.finish()
    out = tmp_path / "demos.parquet"
    r = cli("demos", "import", str(path), "--env", "CartPole-v1", "--topic", "/joint_states",
            "--fields", "position,velocity", "--episode-field", "", "--split-gap", "0.1",
            "--out", str(out))  # fmt: skip
    assert r.code == 0, r.err
    demos = io.read_demos(out)
    np.testing.assert_array_equal(demos.obs, states.astype(np.float32))
    assert demos.episode_index.tolist() == [0] * 5 + [1] * 4
    r = cli("demos", "import", str(path), "--env", "CartPole-v1", "--topic", "/joint_states",
            "--fields", "position,header.seq", "--episode-field", "", "--split-gap", "0.1",
            "--out", str(tmp_path / "x.parquet"))  # fmt: skip
    assert r.code == 2 and "have 3 features; CartPole-v1 observes 4" in r.err
