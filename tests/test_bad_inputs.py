"""Every bad input gets one clear line: exit status 2, exactly one `error:` line on stderr, no
traceback, and nothing written at any output path or beside it.

The cases are a table: command-line values, corrupt and foreign files, mismatched models,
path problems and params files, across every command.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from safetensors.numpy import load_file, save_file

from bco import io
from bco.stages.clone import behavioral_clone
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR, REPO

EXPERTS = REPO / "data" / "experts"


@dataclass(frozen=True)
class Case:
    name: str
    args: tuple[str, ...]  # {f} is the folder of good and bad files, {o} an empty output folder
    expect: str  # what the error line must say
    outputs: tuple[str, ...] = ()  # paths under {o} that must not exist afterwards


def _parquet_with(src: Path, dst: Path, *, meta=None, table=None) -> None:
    t = pq.read_table(src)
    if table is not None:
        t = table(t)
    if meta is not None:
        raw = t.schema.metadata or {}
        t = t.replace_schema_metadata({**raw, b"bco": meta(json.loads(raw[b"bco"]))})
    pq.write_table(t, dst)


def _model_with(src: Path, dst: Path, *, header=None, tensors=None) -> None:
    loaded = load_file(src)
    with open(src, "rb") as f:
        size = int.from_bytes(f.read(8), "little")
        meta = json.loads(f.read(size))["__metadata__"]
    if header is not None:
        meta["bco"] = header(json.loads(meta["bco"]))
    if tensors is not None:
        tensors(loaded)
    save_file(loaded, dst, metadata=meta)


def _set(column: str, values):
    def edit(t: pa.Table) -> pa.Table:
        return t.set_column(t.schema.get_field_index(column), column, values)

    return edit


@pytest.fixture(scope="module")
def files(cartpole_run, tmp_path_factory) -> Path:
    """Good files of a small CartPole run, and bad variants of each kind."""
    f = tmp_path_factory.mktemp("inputs")
    for name in ("demos.parquet", "demo_actions.withheld.parquet", "exploration.parquet"):
        shutil.copy(cartpole_run.folder / name, f / name)
    exploration = io.read_transitions(f / "exploration.parquet")
    idm, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    io.write_model(f / "idm.safetensors", idm)
    demos = io.read_demos(f / "demos.parquet")
    inferred = infer_demo_actions(demos, idm, model_sha256="x")
    io.write_inferred(f / "inferred.parquet", inferred)
    policy, _ = behavioral_clone(
        demos.env, inferred.obs, inferred.actions, arch=LINEAR, config=FAST_TRAIN, seed=0
    )
    io.write_model(f / "policy.safetensors", policy)
    shutil.copy(EXPERTS / "cartpole" / "expert.json", f / "expert.json")
    _bad_tables(f)
    _bad_models(f)
    _bad_other_files(f)
    return f


def _bad_tables(f: Path) -> None:
    demos = f / "demos.parquet"
    n = pq.read_table(demos).num_rows
    _parquet_with(demos, f / "no_env.parquet", meta=lambda m: json.dumps(
        {k: v for k, v in m.items() if k != "env"}).encode())  # fmt: skip
    _parquet_with(demos, f / "obs_dim_text.parquet", meta=lambda m: json.dumps(
        {**m, "env": {**m["env"], "obs_dim": "four"}}).encode())  # fmt: skip
    _parquet_with(demos, f / "meta_list.parquet", meta=lambda m: b"[1, 2]")
    _parquet_with(demos, f / "no_return.parquet", meta=lambda m: json.dumps(
        {k: v for k, v in m.items() if not k.startswith("expert_")}).encode())  # fmt: skip
    _parquet_with(demos, f / "v0_demos.parquet", meta=lambda m: json.dumps(
        {**m, "env": {**m["env"], "env_id": "CartPole-v0"}}).encode())  # fmt: skip
    _parquet_with(demos, f / "meta_not_json.parquet", meta=lambda m: b"{not json")
    _parquet_with(demos, f / "newer_schema.parquet", meta=lambda m: json.dumps(
        {**m, "schema_version": 99}).encode())  # fmt: skip
    _parquet_with(demos, f / "bad_space.parquet", meta=lambda m: json.dumps(
        {**m, "env": {**m["env"], "action_space": {"kind": "discrete", "n": 0, "low": [],
                                                   "high": []}}}).encode())  # fmt: skip
    frames = pq.read_table(demos).column("frame_index").to_numpy()
    dup = frames.copy()
    dup[5] = dup[4]
    _parquet_with(demos, f / "dup_frames.parquet", table=_set("frame_index", pa.array(dup)))
    shuffled = frames.copy()
    shuffled[[3, 4]] = shuffled[[4, 3]]
    _parquet_with(demos, f / "shuffled.parquet", table=_set("frame_index", pa.array(shuffled)))
    episodes = pq.read_table(demos).column("episode_index").to_pylist()
    episodes[7] = None
    _parquet_with(demos, f / "null_episode.parquet",
                  table=_set("episode_index", pa.array(episodes, pa.int64())))  # fmt: skip
    _parquet_with(demos, f / "text_episode.parquet",
                  table=_set("episode_index", pa.array([str(e) for e in range(n)])))  # fmt: skip
    t = pq.read_table(demos)
    doubled = pa.concat_tables([t, t])  # the whole demo file twice
    pq.write_table(doubled.replace_schema_metadata(t.schema.metadata), f / "doubled.parquet")
    obs = t.column("observation.state").combine_chunks().flatten().to_numpy().copy()
    obs[10] = np.nan
    _parquet_with(demos, f / "nan_state.parquet", table=_set(
        "observation.state", pa.FixedSizeListArray.from_arrays(pa.array(obs), 4)))  # fmt: skip
    actions = pq.read_table(f / "exploration.parquet").column("action").to_numpy().copy()
    actions[3] = 7
    _parquet_with(f / "exploration.parquet", f / "action_range.parquet",
                  table=_set("action", pa.array(actions)))  # fmt: skip
    pq.write_table(pa.table({"x": [1, 2]}), f / "foreign.parquet")
    (f / "empty.parquet").write_bytes(b"")


def _bad_models(f: Path) -> None:
    policy = f / "policy.safetensors"
    _model_with(policy, f / "header_not_json.safetensors", header=lambda h: "{nope")
    _model_with(policy, f / "no_role.safetensors", header=lambda h: json.dumps(
        {k: v for k, v in h.items() if k != "role"}))  # fmt: skip
    _model_with(policy, f / "bad_role.safetensors", header=lambda h: json.dumps(
        {**h, "role": "oracle"}))  # fmt: skip
    _model_with(policy, f / "three_actions.safetensors", header=lambda h: json.dumps(
        {**h, "env": {**h["env"], "action_space": {**h["env"]["action_space"], "n": 3}}}),
        tensors=lambda t: t.update({"layers.0.weight": np.zeros((3, 4), np.float32),
                                    "layers.0.bias": np.zeros(3, np.float32)}))  # fmt: skip
    _model_with(policy, f / "bias_shape.safetensors",
                tensors=lambda t: t.update({"layers.0.bias": np.zeros(5, np.float32)}))  # fmt: skip
    _model_with(
        policy,
        f / "output_shape.safetensors",
        tensors=lambda t: t.update({"layers.0.weight": np.zeros((2, 3), np.float32)}),
    )
    _model_with(policy, f / "nan_weight.safetensors", tensors=lambda t: t["layers.0.weight"]
                .__setitem__((0, 0), np.nan))  # fmt: skip
    _model_with(f / "idm.safetensors", f / "nan_idm.safetensors",
                tensors=lambda t: t["input.mean"].__setitem__(0, np.inf))  # fmt: skip
    _model_with(policy, f / "missing_tensor.safetensors", tensors=lambda t: t.pop("input.std"))
    _model_with(
        policy,
        f / "log_std_discrete.safetensors",
        tensors=lambda t: t.update({"head.log_std": np.zeros(2, np.float32)}),
    )
    _model_with(policy, f / "indices_out.safetensors", header=lambda h: json.dumps(
        {**h, "input_indices": [0, 1, 2, 9]}))  # fmt: skip

    def forward(h: dict) -> str:
        return json.dumps({**h, "architecture": {**h["architecture"], "form": "forward"}})

    _model_with(f / "idm.safetensors", f / "forward_no_std.safetensors", header=forward)
    _model_with(policy, f / "forward_policy.safetensors", header=forward)

    def demo_prior(h: dict) -> str:
        return json.dumps({**h, "architecture": {**h["architecture"], "prior": "demos"}})

    _model_with(policy, f / "prior_policy.safetensors", header=demo_prior)


def _mcap(path: Path, states: list, episodes: list[int] | None = None) -> None:
    from mcap.writer import Writer

    with path.open("wb") as out:
        writer = Writer(out)
        writer.start()
        schema = writer.register_schema(name="s", encoding="jsonschema", data=b"{}")
        channel = writer.register_channel("/state", message_encoding="json", schema_id=schema)
        for i, state in enumerate(states):
            msg = {"episode": 0 if episodes is None else episodes[i], "state": state}
            writer.add_message(channel, log_time=i, publish_time=i, data=json.dumps(msg).encode())
        writer.finish()


def _bad_mcaps(f: Path) -> None:
    _mcap(f / "ragged.mcap", [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]] * 3)
    _mcap(f / "nested.mcap", [[[0.0, 0.0], [0.0, 0.0]]] * 4)
    _mcap(f / "one_frame.mcap", [[0.0, 0.0, 0.0, 0.0]] * 4, episodes=[0, 1, 2, 3])
    _mcap(f / "good.mcap", [[0.0, 0.0, 0.0, 0.0]] * 6)
    whole = (f / "good.mcap").read_bytes()
    (f / "truncated.mcap").write_bytes(whole[: len(whole) // 2])


def _bad_datasets(f: Path) -> None:
    """Demo datasets of other tools' layouts, each broken one way."""
    import h5py

    obs = np.zeros((6, 4))
    np.savez(f / "object.npz", obs=np.array([obs[:3], obs[:2]], dtype=object),
             acts=np.zeros(3), indices=np.array([2]))  # fmt: skip
    np.savez(f / "good.npz", obs=obs, acts=np.zeros(4, np.int64), indices=np.array([2]))
    whole = (f / "good.npz").read_bytes()
    (f / "truncated.npz").write_bytes(whole[: len(whole) // 2])
    np.savez(f / "lengths.npz", obs=obs, actions=np.zeros((4, 1)),
             episode_starts=np.array([1, 0, 0, 1, 0, 0], bool))  # fmt: skip
    np.savez(f / "no_indices.npz", obs=obs, acts=np.zeros(4))
    np.savez(f / "narrow.npz", obs=obs[:, :3], acts=np.zeros(4), indices=np.array([2]))
    nan = obs.copy()
    nan[2, 1] = np.nan
    with h5py.File(f / "nan.hdf5", "w") as h:
        h["observations"], h["actions"], h["timeouts"] = nan, np.zeros(6), np.eye(6)[5]
    with h5py.File(f / "lengths.hdf5", "w") as h:
        h["observations"], h["actions"] = obs, np.zeros(5)
    with h5py.File(f / "no_obs.hdf5", "w") as h:
        h["actions"] = np.zeros(5)
    whole = (f / "nan.hdf5").read_bytes()
    (f / "truncated.hdf5").write_bytes(whole[: len(whole) // 3])
    with h5py.File(f / "text.hdf5", "w") as h:
        h["observations"] = np.array([b"abc"] * 6)
    (f / "lerobot" / "meta").mkdir(parents=True)
    (f / "lerobot" / "meta" / "info.json").write_text('{"features": {"observation.image": {}}}')
    (f / "table.csv").write_text("x0,x1,x2,x3\n0,0,0,0\n1,1,1,1\n")
    np.savez(f / "wide_actions.npz", obs=obs[:, :2], acts=np.zeros((4, 2)), indices=np.array([2]))
    np.savez(f / "bad_action.npz", obs=obs, acts=np.full(4, 5), indices=np.array([2]))


def _protobuf_mcap(f: Path) -> None:
    from mcap.writer import Writer

    with (f / "protobuf.mcap").open("wb") as out:
        writer = Writer(out)
        writer.start()
        schema = writer.register_schema(name="s", encoding="protobuf", data=b"")
        channel = writer.register_channel("/state", message_encoding="protobuf", schema_id=schema)
        writer.add_message(channel, log_time=0, publish_time=0, data=b"\x08\x01")
        writer.finish()


def _garbled_mcap(f: Path) -> None:
    """A zstd-compressed MCAP whose chunk bytes are garbled (its records still parse)."""
    from mcap.writer import CompressionType, Writer

    with (f / "garbled.mcap").open("wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start()
        schema = writer.register_schema(name="s", encoding="jsonschema", data=b"{}")
        channel = writer.register_channel("/state", message_encoding="json", schema_id=schema)
        for i in range(200):
            msg = {"episode": 0, "state": [0.1 * i, 0.0, 0.0, 0.0]}
            writer.add_message(channel, log_time=i, publish_time=i, data=json.dumps(msg).encode())
        writer.finish()
    data = bytearray((f / "garbled.mcap").read_bytes())
    frame = data.find(bytes([0x28, 0xB5, 0x2F, 0xFD]))  # the zstd frame inside the chunk
    data[frame + 20 : frame + 60] = bytes(b ^ 0xFF for b in data[frame + 20 : frame + 60])
    (f / "garbled.mcap").write_bytes(bytes(data))


def _bco0_evaluations(f: Path) -> None:
    """BCO(0) evaluation files for bco-alpha: of the good policy (with one key missing), and of
    another file."""
    evaluation = {
        "deterministic": True, "env_id": "CartPole-v1", "episodes": 1, "expert_return": 500.0,
        "mean_length": 9.0, "mean_return": 9.0, "normalized_score": 0.0, "random_return": 20.0,
        "seed": 1000000, "stderr_return": 0.0,
        "policy_sha256": io.file_sha256(f / "policy.safetensors"),
    }  # fmt: skip
    io.write_json(f / "bco0_missing.json", {k: v for k, v in evaluation.items() if k != "seed"})
    io.write_json(f / "bco0_other.json", {**evaluation, "policy_sha256": "0" * 64})


def _bad_other_files(f: Path) -> None:
    _bad_mcaps(f)
    _garbled_mcap(f)
    _protobuf_mcap(f)
    _bad_datasets(f)
    (f / "text.safetensors").write_text("not a model")
    shutil.copy(EXPERTS / "reacher" / "expert.json", f / "reacher_expert.json")
    (f / "expert_not_json.json").write_text("{")
    (f / "expert_nan.json").write_text('{"expert_return": NaN, "random_return": 1.0}')
    (f / "expert_missing.json").write_text('{"random_return": 1.0}')
    (f / "expert_equal.json").write_text('{"expert_return": 5, "random_return": 5}')
    _bco0_evaluations(f)
    (f / "a_folder").mkdir()
    (f / "a_file").write_text("x")
    params = (REPO / "params.yaml").read_text()
    (f / "p_unknown.yaml").write_text(
        params.replace("      steps: 1000 ", "      steps: 1000\n      stride: 3 ")
    )
    (f / "p_type.yaml").write_text(params.replace("episodes: 100 ", "episodes: many ", 1))
    (f / "p_range.yaml").write_text(params.replace("val_fraction: 0.3", "val_fraction: 1.3", 1))
    (f / "p_used.yaml").write_text(params.replace("used: 10 ", "used: 11 ", 1))
    (f / "p_trpo.yaml").write_text(params.replace("n_critic_updates: 20", "n_critic_update: 20", 1))
    (f / "p_hidden.yaml").write_text(params.replace("hidden: 8,8", "hidden: 8,x", 1))
    (f / "p_features.yaml").write_text(params.replace("0-3,6-7", "3-0", 1))
    (f / "p_weighting.yaml").write_text(params.replace("weighting: none", "weighting: most", 1))
    (f / "p_alpha.yaml").write_text(params.replace("alphas: [0.002", "alphas: [-0.002", 1))
    (f / "p_not_yaml.yaml").write_text("domains: [unclosed\n")
    (f / "p_defaults_scalar.yaml").write_text(params.replace("defaults:\n", "defaults: 5\nx:\n", 1))
    (f / "p_domain_scalar.yaml").write_text(
        params.replace("  cartpole:\n    env_id:", "  cartpole: 5\n  other:\n    env_id:", 1)
    )
    (f / "p_twice.yaml").write_text(
        params.replace("    seed: 100\n", "    seed: 100\n    seed: 7\n", 1)
    )
    (f / "p_boolean.yaml").write_text(params.replace("episodes: 100 ", "episodes: true ", 1))
    (f / "p_no_domains.yaml").write_text("bco_alpha: {alphas: [0.01]}\n")
    (f / "p_sde.yaml").write_text(params.replace("n_critic_updates: 20", "use_sde: true", 1))
    (f / "p_schedule.yaml").write_text(
        params.replace("      lr_schedule: cosine\n", "      lr_schedule: warm\n", 1)
    )
    (f / "p_form.yaml").write_text(params.replace("    form: direct ", "    form: inverse ", 1))
    (f / "p_prior.yaml").write_text(params.replace("    prior: uniform ", "    prior: flat ", 1))
    (f / "p_cnn.yaml").write_text(params.replace("policy: MlpPolicy", "policy: CnnPolicy", 1))
    (f / "p_no_env.yaml").write_text(params.replace("env_id: CartPole-v1", "env_id: NoSuch-v0"))
    cartpole_demos = "    demos:\n      episodes: 10             # recorded; the largest"
    sources = (("p_source.yaml", "narrow.npz"), ("p_no_source.yaml", "nope.npz"),
               ("p_few_sources.yaml", "good.npz"))  # fmt: skip
    for name, source in sources:
        sourced = cartpole_demos.replace("    demos:\n", f"    demos:\n      source: {source}\n")
        (f / name).write_text(params.replace(cartpole_demos, sourced, 1))
    (f / "p_dt.yaml").write_text(
        params.replace("env_id: Reacher-v5", "env_id: Reacher-v5\n    env_kwargs: {frame_skip: 0}")
    )
    study = (REPO / "paper" / "params.yaml").read_text()
    (f / "p_sign.yaml").write_text(study.replace("reward_sign: negative", "reward_sign: up", 1))
    (f / "p_study_default.yaml").write_text(study.replace("disc_lr: 0.0003", "disc_lr: 0", 1))


D = "{f}/demos.parquet"
X = "{f}/exploration.parquet"
P = "{f}/policy.safetensors"
IDM = "{f}/idm.safetensors"
INF = "{f}/inferred.parquet"
EX = "{f}/expert.json"
OUT = ("--out", "{o}/out.file")
FIT = ("fit-inverse-model", "--transitions", X, "--max-epochs", "2", *OUT,
       "--metrics-out", "{o}/m.json")  # fmt: skip
EVAL = ("evaluate", "--policy", P, "--expert-summary", EX, "--episodes", "2", *OUT,
        "--metrics-out", "{o}/m.json")  # fmt: skip
INFER = ("infer-demo-actions", "--demos", D, "--model", IDM, *OUT)
CLONE = ("behavioral-clone", "--inferred", INF, "--max-epochs", "2", *OUT,
         "--metrics-out", "{o}/m.json")  # fmt: skip
IMPROVE = ("bco-alpha", "--exploration", X, "--inverse-model", IDM, "--demos", D,
           "--expert-summary", EX, "--max-iterations", "1", "--eval-episodes", "1",
           "--final-episodes", "1", "--out", "{o}/run", "--metrics-out", "{o}/m.json")  # fmt: skip
BOTH = ("out.file", "m.json")

# fmt: off
CASES = [
    # ---- command-line usage: types, unknown options and commands, missing values
    Case("steps-not-a-number", ("explore", "--steps", "abc", *OUT), "'--steps'", ("out.file",)),
    Case("unknown-option", ("explore", "--stepz", "5", *OUT), "No such option: --stepz"),
    Case("option-without-value", ("explore", *OUT, "--steps"), "'--steps' requires an argument"),
    Case("unknown-command", ("explor",), "No such command 'explor'"),
    Case("missing-argument", ("audit",), "Missing argument"),
    Case("unknown-subcommand", ("expert", "tran", "cartpole"), "No such command 'tran'"),
    Case("flag-with-value", ("evaluate", "--stochastic=maybe"), "--stochastic"),
    # ---- numbers out of range
    Case("steps-negative", ("explore", "--steps", "-5", *OUT), "'--steps'", ("out.file",)),
    Case("steps-huge", ("explore", "--steps", str(10**18), *OUT), "'--steps'", ("out.file",)),
    Case("seed-negative", ("explore", "--seed", "-1", *OUT), "'--seed'", ("out.file",)),
    Case("seed-2-70", (*EVAL, "--seed", str(2**70)), "'--seed'", BOTH),
    Case("episodes-zero", (*EVAL[:5], "--episodes", "0", *EVAL[7:]), "'--episodes'", BOTH),
    Case("workers-negative", ("explore", "--workers", "-3", *OUT), "'--workers'", ("out.file",)),
    Case("alpha-inf", (*IMPROVE, "--alpha", "inf"), "'--alpha': Input should be a finite number"),
    Case("alpha-zero", (*IMPROVE, "--alpha", "0"), "'--alpha': Input should be greater than 0"),
    Case("alpha-nan", (*IMPROVE, "--alpha", "nan"), "'--alpha': Input should be a finite number"),
    Case("audit-plot-and-no-plot", ("audit", INF, "--plot", "{o}/a.png", "--no-plot", "--out",
         "{o}/a.json"), "--plot and --no-plot contradict", ("a.json", "a.png")),
    Case("drop-fraction-nan", (*CLONE, "--drop-fraction", "nan"),
         "'--drop-fraction': Input should be a finite number", BOTH),
    Case("lr-nan", (*FIT, "--lr", "nan"), "'--lr': Input should be a finite number", BOTH),
    Case("lr-negative", (*FIT, "--lr", "-0.1"), "'--lr'", BOTH),
    Case("val-fraction-1", (*FIT, "--val-fraction", "1"), "'--val-fraction'", BOTH),
    Case("batch-zero", (*FIT, "--batch-size", "0"), "'--batch-size'", BOTH),
    Case("patience-zero", (*FIT, "--patience", "0"), "'--patience'", BOTH),
    Case(
        "least-negative",
        ("audit", INF, "--least", "-1", "--out", "{o}/a.json"),
        "'--least'",
        ("a.json", "a.png"),
    ),
    Case(
        "max-transitions-zero",
        (
            "demos",
            "--expert",
            str(EXPERTS / "cartpole/policy.safetensors"),
            "--max-transitions",
            "0",
            "--out",
            "{o}/d.parquet",
        ),
        "'--max-transitions'",
        ("d.parquet", "demo_actions.withheld.parquet"),
    ),
    Case("target-nan", (*IMPROVE, "--target-score", "nan"), "'--target-score'"),
    Case("fem-decay-1", ("imitate", "fem", "--fem-decay", "1"), "'--fem-decay'"),
    Case("disc-lr-nan", ("imitate", "gail", "--disc-lr", "nan"), "'--disc-lr'"),
    Case("split-gap-negative", ("demos", "import", "x.mcap", "--split-gap", "-1"), "--split-gap"),
    Case("iteration-negative", (*INFER, "--iteration", "-2"), "'--iteration'", ("out.file",)),
    # ---- values the options accept but the commands refuse
    Case("hidden-not-sizes", (*FIT, "--hidden", "a,b"), "'--hidden': must be 'linear'", BOTH),
    Case(
        "activation-unknown",
        (*FIT, "--hidden", "8", "--activation", "sigmoid"),
        "'--activation': Input should be 'leaky_relu', 'relu' or 'tanh'",
        BOTH,
    ),
    Case("features-out-of-range", (*FIT, "--agent-features", "9"), "out of range", BOTH),
    Case("features-reversed", (*FIT, "--agent-features", "3-1"), "ends before it starts", BOTH),
    Case(
        "unknown-env",
        ("explore", "--env", "NoSuchEnv-v9", *OUT),
        "unknown environment",
        ("out.file",),
    ),
    Case("env-kwargs-not-json", ("explore", "--env-kwargs", "{{x", *OUT), "--env-kwargs"),
    Case("env-kwargs-break-the-env",
         ("explore", "--env", "Pendulum-v1", "--env-kwargs", '{{"g": "x"}}', *OUT),
         "Pendulum-v1 with kwargs {'g': 'x'} fails on reset or step", ("out.file",)),
    Case("hidden-huge", (*FIT, "--hidden", str(10**11)), "layer sizes of 1..16384",
         BOTH),
    Case("env-kwargs-list", ("explore", "--env-kwargs", "[1]", *OUT), "JSON object"),
    Case("audit-contradictory-flags",
         ("audit", INF, "--true-actions", INF, "--without-true-actions", "--out", "{o}/a.json"),
         "contradict", ("a.json", "a.png")),
    Case("export-format", ("export", D, "--to", "csv"), "'csv' is not one of 'mcap'"),
    Case("imitate-method", ("imitate", "bcq", "--demos", D), "unknown method 'bcq'"),
    Case(
        "reward-sign",
        ("imitate", "gail", "--demos", D, "--reward-sign", "up"),
        "'--reward-sign': Input should be 'positive' or 'negative'",
    ),
    Case(
        "too-many-demos",
        (*INFER, "--episodes", "9"),
        "asked for 9 demo trajectories",
        ("out.file",),
    ),
    Case(
        "generator-not-file-key",
        (
            "imitate",
            "gail",
            "--demos",
            D,
            "--true-actions",
            "{f}/demo_actions.withheld.parquet",
            "--generator",
            "params.yaml",
        ),
        "FILE:KEY",
    ),
    # ---- missing, corrupt and foreign files
    Case(
        "missing-input",
        ("behavioral-clone", "--inferred", "{f}/nope.parquet", *OUT),
        "file not found",
        ("out.file",),
    ),
    Case(
        "input-is-folder",
        ("behavioral-clone", "--inferred", "{f}/a_folder", *OUT),
        "file not found",
    ),
    Case(
        "empty-parquet",
        ("infer-demo-actions", "--demos", "{f}/empty.parquet", "--model", IDM, *OUT),
        "not a readable parquet file",
        ("out.file",),
    ),
    Case(
        "foreign-parquet",
        ("infer-demo-actions", "--demos", "{f}/foreign.parquet", "--model", IDM, *OUT),
        "not a bco artifact",
        ("out.file",),
    ),
    Case("corrupt-mcap", ("demos", "import", "{f}/a_file", "--env", "CartPole-v1", "--format",
         "mcap", *OUT), "not a readable MCAP file", ("out.file",)),
    Case("import-unknown-format", ("demos", "import", "{f}/a_file", "--env", "CartPole-v1", *OUT),
         "not a format bco reads", ("out.file",)),
    Case("mcap-truncated", ("demos", "import", "{f}/truncated.mcap", "--env", "CartPole-v1",
         *OUT), "truncated.mcap: not a readable MCAP file", ("out.file",)),
    Case("mcap-ragged", ("demos", "import", "{f}/ragged.mcap", "--env", "CartPole-v1", *OUT),
         "message 2 gives a 3-dim state, the first gave 4", ("out.file",)),
    Case("mcap-nested", ("demos", "import", "{f}/nested.mcap", "--env", "CartPole-v1", *OUT),
         "not a number or a flat list of numbers", ("out.file",)),
    Case("mcap-one-frame", ("demos", "import", "{f}/one_frame.mcap", "--env", "CartPole-v1",
         *OUT), "every one of the 4 episodes has a single state", ("out.file",)),
    Case("env-time-step-zero", ("explore", "--env", "Reacher-v5", "--env-kwargs",
         '{{"frame_skip": 0}}', *OUT), "Reacher-v5 with kwargs {'frame_skip': 0} cannot be built",
         ("out.file",)),
    Case("env-time-step-negative", ("explore", "--env", "Reacher-v5", "--env-kwargs",
         '{{"frame_skip": -2}}', *OUT), "has a time step of -0.02 s", ("out.file",)),
    Case("env-module-missing", ("explore", "--env", "nomodule.x:Point-v0", *OUT),
         "cannot import 'nomodule.x'", ("out.file",)),
    Case("out-under-proc", ("explore", "--steps", "10", "--out", "/proc/bco-x.parquet"),
         "cannot create the output file in /proc"),
    Case("lr-schedule-choice", (*FIT, "--lr-schedule", "warm"),
         "Input should be 'constant' or 'cosine'", ("out.file", "m.json")),
    Case("idm-lr-schedule-choice", ("bco-alpha", "--idm-lr-schedule", "warm", "--out", "{o}/run"),
         "Input should be 'constant' or 'cosine'", ("run",)),
    Case("params-lr-schedule", ("check-params", "{f}/p_schedule.yaml"),
         "lr_schedule: Input should be 'constant' or 'cosine'"),
    Case("inverse-form-choice", (*FIT, "--form", "backward"),
         "Input should be 'direct' or 'forward'", ("out.file", "m.json")),
    Case("params-inverse-form", ("check-params", "{f}/p_form.yaml"),
         "form: Input should be 'direct' or 'forward'"),
    Case("inverse-prior-choice", (*FIT, "--prior", "flat"),
         "Input should be 'uniform' or 'demos'", ("out.file", "m.json")),
    Case("params-inverse-prior", ("check-params", "{f}/p_prior.yaml"),
         "prior: Input should be 'uniform' or 'demos'"),
    Case("inverse-prior-on-a-classifier", (*FIT, "--prior", "demos"),
         "inverse_model.prior demos needs form forward", ("out.file", "m.json")),
    Case("inverse-prior-on-an-ensemble", (*FIT, "--form", "forward", "--prior", "demos",
                                          "--ensemble", "2"),
         "ensemble 2 mixes several (use ensemble 1)", ("out.file", "m.json")),
    Case("explore-strategy-choice", ("explore", "--strategy", "best", *OUT),
         "Input should be 'fixed' or 'auto'", ("out.file",)),
    Case("explore-auto-features", ("explore", "--strategy", "auto", "--demos", D,
                                   "--agent-features", "9", *OUT), "out of range", ("out.file",)),
    Case("explore-auto-too-few-steps", ("explore", "--strategy", "auto", "--demos", D,
                                        "--steps", "4", *OUT),
         "too few for 5 candidate explorations", ("out.file",)),
    Case("explore-auto-other-env", ("explore", "--env", "MountainCar-v0", "--strategy", "auto",
                                    "--demos", D, *OUT),
         "not of --env MountainCar-v0", ("out.file",)),
    Case("explore-probe-share-range", ("explore", "--probe-share", "1.5", *OUT),
         "'--probe-share'", ("out.file",)),
    Case("demos-actions-choice", ("demos", "--actions", "sometimes", "--out", "{o}/d.parquet"),
         "Input should be 'mode' or 'sampled'", ("d.parquet",)),
    Case("sweep-port-range", ("sweep", "--address", "127.0.0.1:99999"),
         "port 99999 is outside 1..65535"),
    Case("params-use-sde", ("check-params", "{f}/p_sde.yaml"), "use_sde: true cannot be exported"),
    Case("expert-use-sde", ("expert", "train", "cartpole", "--params", "{f}/p_sde.yaml", "--out",
         "{o}/e"), "use_sde: true cannot be exported", ("e",)),
    Case("params-policy-class", ("check-params", "{f}/p_cnn.yaml"),
         "policy 'CnnPolicy' cannot be exported"),
    Case("params-env-unbuildable", ("check-params", "{f}/p_no_env.yaml"),
         "domains.cartpole: unknown environment 'NoSuch-v0'"),
    Case("params-env-time-step", ("check-params", "{f}/p_dt.yaml"),
         "domains.reacher: Reacher-v5 with kwargs {'frame_skip': 0} cannot be built"),
    Case("mcap-garbled-chunk", ("demos", "import", "{f}/garbled.mcap", "--env", "CartPole-v1",
         *OUT), "garbled.mcap: not a readable MCAP file", ("out.file",)),
    Case("mcap-protobuf", ("demos", "import", "{f}/protobuf.mcap", "--env", "CartPole-v1", *OUT),
         "is protobuf-encoded; bco imports JSON messages and ROS 2", ("out.file",)),
    Case("npz-object-array", ("demos", "import", "{f}/object.npz", "--env", "CartPole-v1", *OUT),
         "'obs' is an object array, which only a pickle can load", ("out.file",)),
    Case("npz-truncated", ("demos", "import", "{f}/truncated.npz", "--env", "CartPole-v1", *OUT),
         "not a readable npz file", ("out.file",)),
    Case("npz-lengths", ("demos", "import", "{f}/lengths.npz", "--env", "CartPole-v1", *OUT),
         "4 actions for 6 states", ("out.file",)),
    Case("npz-missing-key", ("demos", "import", "{f}/no_indices.npz", "--format", "imitation",
         "--env", "CartPole-v1", *OUT), "no 'indices' array", ("out.file",)),
    Case("npz-wrong-shape", ("demos", "import", "{f}/narrow.npz", "--env", "CartPole-v1", *OUT),
         "have 3 features; CartPole-v1 observes 4", ("out.file",)),
    Case("npz-action-range", ("demos", "import", "{f}/bad_action.npz", "--env", "CartPole-v1",
         *OUT), "actions outside 0..1 for CartPole-v1", ("out.file",)),
    Case("npz-action-width", ("demos", "import", "{f}/wide_actions.npz", "--env",
         "MountainCarContinuous-v0", *OUT),
         "actions have 2 dimensions, MountainCarContinuous-v0 takes 1", ("out.file",)),
    Case("hdf5-nan", ("demos", "import", "{f}/nan.hdf5", "--env", "CartPole-v1", *OUT),
         "1 states hold NaN or infinite values", ("out.file",)),
    Case("hdf5-lengths", ("demos", "import", "{f}/lengths.hdf5", "--env", "CartPole-v1", *OUT),
         "'actions' has 5 rows, 'observations' 6", ("out.file",)),
    Case("hdf5-missing-key", ("demos", "import", "{f}/no_obs.hdf5", "--env", "CartPole-v1",
         *OUT), "no 'observations' dataset", ("out.file",)),
    Case("hdf5-truncated", ("demos", "import", "{f}/truncated.hdf5", "--env", "CartPole-v1",
         *OUT), "not a readable HDF5 file", ("out.file",)),
    Case("hdf5-text", ("demos", "import", "{f}/text.hdf5", "--env", "CartPole-v1", *OUT),
         "'observations' holds |S3 values, expected numbers", ("out.file",)),
    Case("lerobot-missing-feature", ("demos", "import", "{f}/lerobot", "--env", "CartPole-v1",
         *OUT), "no feature 'observation.state'", ("out.file",)),
    Case("table-missing-episodes", ("demos", "import", "{f}/table.csv", "--env", "CartPole-v1",
         "--obs-columns", "x0,x1,x2,x3", *OUT), "no episode column 'episode_index'",
         ("out.file",)),
    Case("table-missing-column", ("demos", "import", "{f}/table.csv", "--env", "CartPole-v1",
         "--obs-columns", "x0,x9", *OUT), "no column 'x9'", ("out.file",)),
    Case("obs-keys-not-dict", ("demos", "import", "{f}/good.npz", "--format", "minari", "--env",
         "CartPole-v1", *OUT), "Minari cannot read the dataset", ("out.file",)),
    Case("import-missing", ("demos", "import", "{f}/nope.npz", "--env", "CartPole-v1", *OUT),
         "nope.npz", ("out.file",)),
    Case("std-head-input-discrete", ("fit-inverse-model", "--transitions", X, "--std-head",
         "input", *OUT, "--metrics-out", "{o}/m.json"), "--std-head input is for continuous",
         BOTH),
    Case("evaluate-demos-other-env", ("evaluate", "--policy", P, "--demos", "{f}/v0_demos.parquet",
         "--episodes", "1", *OUT, "--metrics-out", "{o}/m.json"), "does not fit", BOTH),
    Case("bco-alpha-no-demonstrator-return", ("bco-alpha", "--exploration", X, "--inverse-model",
         IDM, "--demos", "{f}/no_return.parquet", "--against", "demonstrator",
         "--max-iterations", "1", "--out", "{o}/run", "--metrics-out", "{o}/m.json"),
         "no return to judge the iterations by", ("run", "m.json")),
    Case("bco0-evaluation-alone", (*IMPROVE, "--bco0-evaluation", "{f}/bco0_other.json"),
         "--bco0-evaluation needs --bco0-policy", ("run", "m.json")),
    Case("bco0-policy-not-a-policy", (*IMPROVE, "--bco0-policy", IDM),
         "found an inverse model", ("run", "m.json")),
    Case("bco0-policy-other-architecture", (*IMPROVE, "--bco0-policy", P, "--hidden", "8"),
         "the policy settings ask for 8", ("run", "m.json")),
    Case("bco0-evaluation-other-policy", (*IMPROVE, "--bco0-policy", P, "--bco0-evaluation",
         "{f}/bco0_other.json"), "evaluates the policy with sha256 0000", ("run", "m.json")),
    Case("bco0-evaluation-missing-key", (*IMPROVE, "--bco0-policy", P, "--bco0-evaluation",
         "{f}/bco0_missing.json"), "evaluation metrics seed: Field required", ("run", "m.json")),
    Case("against-unknown", ("evaluate", "--policy", P, "--against", "teacher", *OUT),
         "Input should be 'auto', 'expert' or 'demonstrator'", BOTH),
    Case("params-source-misfit", ("check-params", "{f}/p_source.yaml"),
         "domains.cartpole.demos.source: "),
    Case("params-source-missing", ("check-params", "{f}/p_no_source.yaml"),
         "nope.npz: demonstration dataset file not found"),
    Case("params-source-too-few", ("check-params", "{f}/p_few_sources.yaml"),
         "good.npz holds 2 trajectories, but demos.used or bco_alpha.demo_counts ask for 10"),
    Case("mcap-no-fields", ("demos", "import", "{f}/a_file", "--format", "mcap", "--fields", " , ",
         *OUT),
         "--fields names no message field", ("out.file",)),
    Case(
        "wrong-schema",
        ("fit-inverse-model", "--transitions", D, *OUT),
        "expected a transitions file",
    ),
    Case(
        "meta-without-env",
        (*INFER[:2], "{f}/no_env.parquet", *INFER[3:]),
        "env: Field required",
        ("out.file",),
    ),
    Case(
        "meta-obs-dim-text",
        (*INFER[:2], "{f}/obs_dim_text.parquet", *INFER[3:]),
        "env.obs_dim",
        ("out.file",),
    ),
    Case(
        "meta-list",
        (*INFER[:2], "{f}/meta_list.parquet", *INFER[3:]),
        "metadata must be a JSON object",
    ),
    Case("meta-not-json", (*INFER[:2], "{f}/meta_not_json.parquet", *INFER[3:]), "not JSON"),
    Case(
        "meta-newer-schema",
        (*INFER[:2], "{f}/newer_schema.parquet", *INFER[3:]),
        "newer than this bco understands",
    ),
    Case(
        "meta-bad-space",
        (*INFER[:2], "{f}/bad_space.parquet", *INFER[3:]),
        "a discrete space has n >= 1",
    ),
    Case(
        "duplicate-frames",
        (*INFER[:2], "{f}/dup_frames.parquet", *INFER[3:]),
        "duplicated or shuffled rows",
        ("out.file",),
    ),
    Case(
        "shuffled-frames",
        (*INFER[:2], "{f}/shuffled.parquet", *INFER[3:]),
        "frames must run 0, 1, 2",
    ),
    Case("doubled-file", (*INFER[:2], "{f}/doubled.parquet", *INFER[3:]), "not contiguous"),
    Case(
        "null-episode",
        (*INFER[:2], "{f}/null_episode.parquet", *INFER[3:]),
        "'episode_index' has 1 missing values",
    ),
    Case(
        "text-episode",
        (*INFER[:2], "{f}/text_episode.parquet", *INFER[3:]),
        "'episode_index' must hold integers",
    ),
    Case("nan-state", (*INFER[:2], "{f}/nan_state.parquet", *INFER[3:]), "NaN or infinite"),
    Case(
        "action-out-of-range",
        (*FIT[:2], "{f}/action_range.parquet", *FIT[3:]),
        "actions outside 0..1",
        BOTH,
    ),
    # ---- models: corrupt, malformed, or not what the command is about to do
    Case("text-as-model", (*EVAL[:2], "{f}/text.safetensors", *EVAL[3:]), "not a bco model", BOTH),
    Case(
        "header-not-json",
        (*EVAL[:2], "{f}/header_not_json.safetensors", *EVAL[3:]),
        "metadata is not valid JSON",
        BOTH,
    ),
    Case(
        "header-no-role",
        (*EVAL[:2], "{f}/no_role.safetensors", *EVAL[3:]),
        "model metadata role: Field required",
        BOTH,
    ),
    Case("header-bad-role", (*EVAL[:2], "{f}/bad_role.safetensors", *EVAL[3:]), "role", BOTH),
    Case(
        "bias-shape",
        (*EVAL[:2], "{f}/bias_shape.safetensors", *EVAL[3:]),
        "'layers.0.bias' has shape (5,)",
        BOTH,
    ),
    Case(
        "output-shape",
        (*EVAL[:2], "{f}/output_shape.safetensors", *EVAL[3:]),
        "'layers.0.weight' has shape (2, 3)",
        BOTH,
    ),
    Case(
        "nan-weight",
        (*EVAL[:2], "{f}/nan_weight.safetensors", *EVAL[3:]),
        "'layers.0.weight' holds NaN",
        BOTH,
    ),
    Case(
        "nan-in-inverse-model",
        (*INFER[:4], "{f}/nan_idm.safetensors", *INFER[5:]),
        "'input.mean' holds NaN or infinite values",
        ("out.file",),
    ),
    Case(
        "missing-tensor",
        (*EVAL[:2], "{f}/missing_tensor.safetensors", *EVAL[3:]),
        "missing the tensor 'input.std'",
        BOTH,
    ),
    Case(
        "log-std-on-discrete",
        (*EVAL[:2], "{f}/log_std_discrete.safetensors", *EVAL[3:]),
        "discrete-action model has a 'head.log_std'",
        BOTH,
    ),
    Case(
        "forward-model-without-std",
        (*INFER[:4], "{f}/forward_no_std.safetensors", *INFER[5:]),
        "a forward model needs the tensor 'head.log_std'",
        ("out.file",),
    ),
    Case(
        "forward-form-on-a-policy",
        (*EVAL[:2], "{f}/forward_policy.safetensors", *EVAL[3:]),
        "only an inverse model of discrete actions can be a forward model",
        BOTH,
    ),
    Case(
        "demo-prior-on-a-policy",
        (*EVAL[:2], "{f}/prior_policy.safetensors", *EVAL[3:]),
        "only a single forward model can fit an action prior to demos",
        BOTH,
    ),
    Case(
        "indices-out-of-obs",
        (*EVAL[:2], "{f}/indices_out.safetensors", *EVAL[3:]),
        "not features of the 4-dim observation",
        BOTH,
    ),
    Case(
        "inverse-model-as-policy",
        (*EVAL[:2], IDM, *EVAL[3:]),
        "expected a policy or expert, found an inverse model",
        BOTH,
    ),
    Case(
        "policy-as-inverse-model",
        (*INFER[:4], P, *INFER[5:]),
        "expected an inverse model",
        ("out.file",),
    ),
    Case(
        "header-claims-other-space",
        (*EVAL[:2], "{f}/three_actions.safetensors", *EVAL[3:]),
        "does not fit CartPole-v1 as built",
        BOTH,
    ),
    Case(
        "policy-as-expert",
        ("demos", "--expert", P, "--out", "{o}/d.parquet"),
        "expected an expert, found a policy",
        ("d.parquet",),
    ),
    Case(
        "model-of-other-env",
        (
            "infer-demo-actions",
            "--demos",
            D,
            "--model",
            str(EXPERTS / "reacher/policy.safetensors"),
            *OUT,
        ),
        "expected an inverse model",
    ),
    # ---- expert summaries
    Case(
        "summary-of-other-env",
        (*EVAL[:4], "{f}/reacher_expert.json", *EVAL[5:]),
        "an expert summary of Reacher-v5, but the policy acts in CartPole-v1",
        BOTH,
    ),
    Case(
        "summary-not-json",
        (*EVAL[:4], "{f}/expert_not_json.json", *EVAL[5:]),
        "not a valid expert summary file",
        BOTH,
    ),
    Case("summary-nan", (*EVAL[:4], "{f}/expert_nan.json", *EVAL[5:]), "finite", BOTH),
    Case(
        "summary-missing-key",
        (*EVAL[:4], "{f}/expert_missing.json", *EVAL[5:]),
        "expert_return: Field required",
        BOTH,
    ),
    Case(
        "summary-equal-returns",
        (*EVAL[:4], "{f}/expert_equal.json", *EVAL[5:]),
        "cannot be normalised",
        BOTH,
    ),
    Case(
        "bco-alpha-summary-other-env",
        (*IMPROVE[:8], "{f}/reacher_expert.json", *IMPROVE[9:]),
        "an expert summary of Reacher-v5",
        ("m.json", "run"),
    ),
    # ---- output paths
    Case("out-is-folder", ("explore", "--steps", "10", "--out", "{f}/a_folder"), "is a folder"),
    Case(
        "out-parent-is-file",
        ("explore", "--steps", "10", "--out", "{f}/a_file/x.parquet"),
        "a_file is a file",
    ),
    Case("metrics-out-is-folder", (*FIT[:-1], "{f}/a_folder"), "is a folder", ("out.file",)),
    Case(
        "metrics-parent-is-file",
        (*EVAL[:-1], "{f}/a_file/m.json"),
        "a_file is a file",
        ("out.file",),
    ),
    Case(
        "actions-out-blocked",
        (
            "demos",
            "--expert",
            str(EXPERTS / "cartpole/policy.safetensors"),
            "--episodes",
            "1",
            "--out",
            "{o}/d.parquet",
            "--actions-out",
            "{f}/a_file/a.parquet",
        ),
        "a_file is a file",
        ("d.parquet",),
    ),
    Case("out-is-the-input", ("audit", INF, "--out", INF), "is also an input of this command"),
    Case("out-is-the-policy", (*EVAL[:-4], "--out", P, "--metrics-out", "{o}/m.json"),
         "is also an input", ("m.json",)),
    Case("same-path-twice", (*FIT[:-1], "{o}/out.file"), "two outputs share one path", BOTH),
    Case(
        "audit-plot-blocked",
        ("audit", INF, "--out", "{o}/a.json", "--plot", "{f}/a_file/a.png"),
        "a_file is a file",
        ("a.json",),
    ),
    Case(
        "run-folder-is-file",
        (*IMPROVE[:-4], "--out", "{f}/a_file", "--metrics-out", "{o}/m.json"),
        "is a file; give a folder",
        ("m.json",),
    ),
    Case("report-no-metrics", ("report", "--data", "{o}/nothing"), "no metrics found"),
    # ---- params files
    Case(
        "params-unknown-key",
        ("check-params", "{f}/p_unknown.yaml"),
        "domains.cartpole.explore.stride: unknown key",
    ),
    Case(
        "params-wrong-type",
        ("check-params", "{f}/p_type.yaml"),
        "p_type.yaml: defaults.evaluate.episodes: Input should be a valid integer, unable to "
        "parse string as an integer",
    ),
    Case(
        "params-out-of-range", ("check-params", "{f}/p_range.yaml"), "inverse_model.val_fraction"
    ),
    Case("params-used-too-many", ("check-params", "{f}/p_used.yaml"), "used (11) is more than"),
    Case("params-trpo-key", ("check-params", "{f}/p_trpo.yaml"), "not TRPO settings"),
    Case("params-hidden", ("check-params", "{f}/p_hidden.yaml"), "inverse_model.hidden"),
    Case("params-features", ("check-params", "{f}/p_features.yaml"), "ends before it starts"),
    Case(
        "params-weighting",
        ("check-params", "{f}/p_weighting.yaml"),
        "p_weighting.yaml: defaults.policy.weighting: Input should be 'none', 'confidence' or",
    ),
    Case("params-alpha", ("check-params", "{f}/p_alpha.yaml"), "bco_alpha.alphas.0"),
    Case("params-not-yaml", ("check-params", "{f}/p_not_yaml.yaml"), "not valid YAML"),
    Case("report-params-unknown-key", ("report", "--params", "{f}/p_unknown.yaml"), "unknown key"),
    Case("params-defaults-scalar", ("check-params", "{f}/p_defaults_scalar.yaml"),
         "defaults: expected a mapping of sections"),
    Case("params-domain-scalar", ("check-params", "{f}/p_domain_scalar.yaml"),
         "domains.cartpole: expected a mapping of sections"),
    Case("params-key-twice", ("check-params", "{f}/p_twice.yaml"),
         "'seed' is written twice in one mapping"),
    Case("params-boolean", ("check-params", "{f}/p_boolean.yaml"),
         "defaults.evaluate.episodes: expected a value of the setting's type, not true/false"),
    Case("params-no-domains", ("check-params", "{f}/p_no_domains.yaml"), "'domains' mapping"),
    Case(
        "params-reward-sign",
        ("check-params", str(REPO / "params.yaml"), "--study", "{f}/p_sign.yaml"),
        "p_sign.yaml: adversarial.domains.mountaincar.reward_sign: Input should be",
    ),
    Case(
        "params-study-default",
        ("check-params", str(REPO / "params.yaml"), "--study", "{f}/p_study_default.yaml"),
        "adversarial.defaults.disc_lr: Input should be greater than 0",
    ),
    Case("params-binary", ("check-params", D), "not a text file; expected a YAML params file"),
    Case("report-params-binary", ("report", "--params", D), "not a text file"),
    Case("minari-bad-id", ("export", X, "--to", "minari", "--out", "{o}/m", "--dataset-id",
         "bad id"), "Malformed dataset ID", ("m",)),
    Case("params-missing", ("check-params", "{f}/nope.yaml"), "params file not found"),
    Case(
        "params-stamp-blocked",
        ("check-params", str(REPO / "params.yaml"), "--stamp", "{f}/a_file/x"),
        "a_file is a file",
    ),
    Case(
        "expert-unknown-domain",
        ("expert", "train", "pong", "--params", str(REPO / "params.yaml"), "--out", "{o}/e"),
        "unknown domain 'pong'",
        ("e",),
    ),
]
# fmt: on


def test_the_table_is_large_and_distinct():
    assert len(CASES) >= 60
    assert len({c.name for c in CASES}) == len(CASES)
    assert len({c.args for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_is_refused_with_one_line(cli, files, tmp_path, case):
    out = tmp_path / "out"
    out.mkdir()
    before = sorted(p.name for p in files.iterdir())
    args = [a.format(f=files, o=out) for a in case.args]
    r = cli(*args)
    assert r.code == 2, (r.code, r.out, r.err)
    lines = r.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.err
    assert "Traceback" not in r.err
    assert case.expect in lines[0], lines[0]
    for name in case.outputs:
        assert not (out / name).exists(), name
    assert list(out.iterdir()) == [], list(out.iterdir())  # nothing written, nothing beside
    assert sorted(p.name for p in files.iterdir()) == before  # no temporary left among inputs
