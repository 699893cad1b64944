"""`bco demos import` on every format, each file written in its library's own layout (by Minari
itself for Minari): importing gives back the states, episodes, frames, actions and rewards that
were written, and the inverse model labels the imported CartPole demos as the true actions."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bco import io
from bco.analysis.audit import score_inferred_actions
from bco.envs import EnvSpec
from bco.io.interop import Trajectory, write_imitation, write_minari
from bco.stages.infer import infer_demo_actions
from bco.stages.inverse_model import fit_inverse_model

from .conftest import FAST_TRAIN, LINEAR


@dataclass
class Written:
    """What a test file holds, as the importer should give it back."""

    obs: list[np.ndarray]  # per episode, every state the import keeps
    acts: list[np.ndarray]  # per episode, one action per kept transition
    returns: list[float] | None


@pytest.fixture(scope="module")
def episodes(cartpole_run) -> list[Trajectory]:
    """The CartPole expert's demos: T + 1 states, T true actions, a reward of 1 per step."""
    demos = io.read_demos(cartpole_run.demos)
    actions = io.read_demo_actions(cartpole_run.withheld)
    out = []
    for e in np.unique(demos.episode_index):
        obs = demos.obs[demos.episode_index == e].astype(np.float64)
        acts = actions.actions[actions.episode_index == e]
        out.append(Trajectory(obs, acts, np.ones(len(acts)), terminal=False, truncated=True))
    return out


def _sb3(path: Path, eps: list[Trajectory]) -> Written:
    """stable-baselines' ExpertDataset npz: no final state, so the last transition is lost."""
    obs = np.concatenate([t.obs[:-1] for t in eps])
    starts = np.concatenate([np.arange(len(t.acts)) == 0 for t in eps])
    np.savez(
        path,
        obs=obs,
        actions=np.concatenate([t.acts for t in eps]).reshape(-1, 1),
        rewards=np.concatenate([t.rews for t in eps]),
        episode_starts=starts,
        episode_returns=np.array([t.rews.sum() + 7 for t in eps]),  # its own, not the sum
    )
    return Written(
        [t.obs[:-1] for t in eps], [t.acts[:-1] for t in eps], [t.rews.sum() + 7 for t in eps]
    )


def _imitation_npz(path: Path, eps: list[Trajectory]) -> Written:
    """imitation.data.types.save's npz: T + 1 states per trajectory, split points on acts."""
    lengths = np.array([len(t.acts) for t in eps])
    np.savez_compressed(
        path,
        obs=np.concatenate([t.obs for t in eps]),
        acts=np.concatenate([t.acts for t in eps]),
        indices=np.cumsum(lengths)[:-1],
        rews=np.concatenate([t.rews for t in eps]),
        terminal=np.array([t.terminal for t in eps]),
    )
    return Written([t.obs for t in eps], [t.acts for t in eps], [t.rews.sum() for t in eps])


def _imitation_parquet(path: Path, eps: list[Trajectory]) -> Written:
    write_imitation(path, eps)
    return Written([t.obs for t in eps], [t.acts for t in eps], [t.rews.sum() for t in eps])


def _imitation_saved(path: Path, eps: list[Trajectory]) -> Written:
    """imitation's `save` of today: a Hugging Face dataset folder (Arrow stream files)."""
    path.mkdir()
    table = pa.table(
        {
            "obs": [t.obs.tolist() for t in eps],
            "acts": [t.acts.tolist() for t in eps],
            "infos": [["{}"] * len(t.acts) for t in eps],
            "terminal": [t.terminal for t in eps],
            "rews": [t.rews.tolist() for t in eps],
        }
    )
    with pa.ipc.new_stream(path / "data-00000-of-00001.arrow", table.schema) as writer:
        writer.write_table(table)
    (path / "state.json").write_text(json.dumps({"_data_files": []}))
    return Written([t.obs for t in eps], [t.acts for t in eps], [t.rews.sum() for t in eps])


def _d4rl(path: Path, eps: list[Trajectory], *, next_observations: bool = True) -> Written:
    """D4RL's flat HDF5: an episode ends where `timeouts` (or `terminals`) is set."""
    with h5py.File(path, "w") as f:
        f["observations"] = np.concatenate([t.obs[:-1] for t in eps])
        f["actions"] = np.concatenate([t.acts for t in eps])
        f["rewards"] = np.concatenate([t.rews for t in eps])
        f["terminals"] = np.zeros(sum(len(t.acts) for t in eps), bool)
        f["timeouts"] = np.concatenate([np.arange(len(t.acts)) == len(t.acts) - 1 for t in eps])
        if next_observations:
            f["next_observations"] = np.concatenate([t.obs[1:] for t in eps])
    if next_observations:
        return Written([t.obs for t in eps], [t.acts for t in eps], [t.rews.sum() for t in eps])
    return Written(
        [t.obs[:-1] for t in eps], [t.acts[:-1] for t in eps], [t.rews[:-1].sum() for t in eps]
    )


def _lerobot(path: Path, eps: list[Trajectory], *, version: str = "v3.0") -> Written:
    """A LeRobot dataset folder: one row per frame; the last frame's action leads nowhere."""
    frames = []
    for e, t in enumerate(eps):
        n = len(t.obs)
        acts = np.concatenate([t.acts, t.acts[-1:]]).astype(np.float32).reshape(-1, 1)
        frames.append(
            pa.table(
                {
                    "observation.state": pa.array(t.obs.astype(np.float32).tolist()),
                    "action": pa.array(acts.tolist()),
                    "next.reward": pa.array(np.concatenate([t.rews, [0.0]]).astype(np.float32)),
                    "timestamp": pa.array(np.arange(n, dtype=np.float32) * 0.02),
                    "frame_index": pa.array(np.arange(n)),
                    "episode_index": pa.array(np.full(n, e)),
                    "task_index": pa.array(np.zeros(n, np.int64)),
                }
            )
        )
    (path / "meta").mkdir(parents=True)
    features = {
        "observation.state": {"dtype": "float32", "shape": [4], "names": None},
        "action": {"dtype": "float32", "shape": [1], "names": None},
    }
    (path / "meta" / "info.json").write_text(
        json.dumps({"codebase_version": version, "fps": 50, "features": features})
    )
    data = path / "data" / "chunk-000"
    data.mkdir(parents=True)
    if version == "v3.0":  # many episodes per file, here shuffled to check the frame order
        table = pa.concat_tables(frames)
        order = np.random.default_rng(0).permutation(table.num_rows)
        pq.write_table(table.take(order), data / "file-000.parquet")
    else:
        for e, table in enumerate(frames):
            pq.write_table(table, data / f"episode_{e:06d}.parquet")
    obs = [t.obs.astype(np.float32) for t in eps]
    return Written(obs, [t.acts for t in eps], [t.rews.sum() for t in eps])


def _csv(path: Path, eps: list[Trajectory]) -> Written:
    rows = ["run,x0,x1,x2,x3,push"]
    for e, t in enumerate(eps):
        acts = np.concatenate([t.acts, [0]])
        rows += [
            f"{e},{','.join(repr(float(v)) for v in s)},{a}"
            for s, a in zip(t.obs, acts, strict=True)
        ]
    path.write_text("\n".join(rows) + "\n")
    return Written([t.obs for t in eps], [t.acts for t in eps], None)


def _minari(path: Path, eps: list[Trajectory]) -> Written:
    """Written by Minari itself (its datasets folder `path`), imported by the dataset's folder."""
    write_minari(path, MINARI_ID, EnvSpec("CartPole-v1").describe(), eps)
    return Written(
        [t.obs.astype(np.float32) for t in eps], [t.acts for t in eps], [t.rews.sum() for t in eps]
    )


MINARI_ID = "cartpole/expert-v0"


FORMATS = {
    "minari": (_minari, "minari", ()),
    "sb3": (_sb3, "rollouts.npz", ()),
    "imitation-npz": (_imitation_npz, "rollouts.npz", ()),
    "imitation-parquet": (_imitation_parquet, "rollouts.parquet", ()),
    "imitation-saved": (_imitation_saved, "saved", ()),
    "d4rl": (_d4rl, "expert.hdf5", ()),
    "d4rl-no-next": (lambda p, e: _d4rl(p, e, next_observations=False), "expert.h5", ()),
    "lerobot-v3": (_lerobot, "lerobot", ()),
    "lerobot-v2.1": (lambda p, e: _lerobot(p, e, version="v2.1"), "lerobot", ()),
    "csv": (
        _csv,
        "demos.csv",
        ("--obs-columns", "x0,x1,x2,x3", "--episode-column", "run", "--action-columns", "push"),
    ),
}


def _imported(folder: Path) -> tuple[object, object | None]:
    demos = io.read_demos(folder / "demos.parquet")
    withheld = folder / "demo_actions.withheld.parquet"
    return demos, io.read_demo_actions(withheld) if withheld.exists() else None


@pytest.fixture(scope="module")
def idm(cartpole_run):
    exploration = io.read_transitions(cartpole_run.exploration)
    model, _ = fit_inverse_model(exploration, (0, 1, 2, 3), arch=LINEAR, config=FAST_TRAIN, seed=0)
    return model


@pytest.mark.parametrize("name", FORMATS)
def test_import_gives_back_what_was_written(cli, episodes, idm, tmp_path, name):
    write, file_name, flags = FORMATS[name]
    source = tmp_path / file_name
    written = write(source, episodes)
    target = source / MINARI_ID if name == "minari" else source
    out = tmp_path / "out"
    r = cli("demos", "import", str(target), "--env", "CartPole-v1", "--out",
            str(out / "demos.parquet"), *flags)  # fmt: skip
    assert r.code == 0, r.err
    demos, actions = _imported(out)
    assert demos.n_episodes == len(written.obs)
    for e, (obs, acts) in enumerate(zip(written.obs, written.acts, strict=True)):
        rows = demos.episode_index == e
        assert np.array_equal(demos.frame_index[rows], np.arange(len(obs)))
        np.testing.assert_array_equal(demos.obs[rows], obs.astype(np.float32))
        assert actions is not None
        assert np.array_equal(actions.actions[actions.episode_index == e], acts)
    assert demos.meta.get("demonstrator_episode_returns") == written.returns
    # The inverse model labels the imported states as the demonstrator acted.
    inferred = infer_demo_actions(demos, idm, model_sha256="x")
    assert score_inferred_actions(inferred, actions)["accuracy"] >= 0.99


def test_a_minari_dataset_is_found_by_its_id(cli, episodes, tmp_path, monkeypatch):
    written = _minari(tmp_path / "datasets", episodes)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    out = tmp_path / "out" / "demos.parquet"
    r = cli("demos", "import", MINARI_ID, "--env", "CartPole-v1", "--out", str(out))
    assert r.code == 0, r.err
    demos, _ = _imported(out.parent)
    np.testing.assert_array_equal(demos.obs[demos.episode_index == 0], written.obs[0])


def test_obs_indices_map_another_layout_onto_the_environment(cli, episodes, tmp_path):
    """An older gym version's wider state (here: two always-zero features after the four), cut
    to the environment's observation; a mapping that still does not fit is refused."""
    wider = [
        Trajectory(np.hstack([t.obs, np.zeros((len(t.obs), 2))]), t.acts, t.rews, False, True)
        for t in episodes
    ]
    source = tmp_path / "wide.npz"
    _imitation_npz(source, wider)
    out = tmp_path / "demos.parquet"
    r = cli("demos", "import", str(source), "--env", "CartPole-v1", "--out", str(out))
    assert r.code == 2 and "have 6 features; CartPole-v1 observes 4" in r.err
    assert not out.exists()
    r = cli("demos", "import", str(source), "--env", "CartPole-v1", "--obs-indices", "0-3",
            "--out", str(out))  # fmt: skip
    assert r.code == 0, r.err
    np.testing.assert_array_equal(
        io.read_demos(out).obs[:3], episodes[0].obs[:3].astype(np.float32)
    )
    r = cli("demos", "import", str(source), "--env", "CartPole-v1", "--obs-indices", "0-2",
            "--out", str(tmp_path / "x.parquet"))  # fmt: skip
    assert r.code == 2 and "--obs-indices 0-2 picks 3; CartPole-v1 observes 4" in r.err


def test_an_action_free_dataset_imports_states_only(cli, episodes, tmp_path):
    """A LeRobot dataset without an `action` feature: states only, no withheld file."""
    _lerobot(tmp_path / "lerobot", episodes)
    for f in (tmp_path / "lerobot" / "data").rglob("*.parquet"):
        pq.write_table(pq.read_table(f).drop(["action"]), f)
    out = tmp_path / "out" / "demos.parquet"
    r = cli("demos", "import", str(tmp_path / "lerobot"), "--env", "CartPole-v1", "--out", str(out))
    assert r.code == 0, r.err
    assert [p.name for p in out.parent.iterdir()] == ["demos.parquet"]
    assert io.read_demos(out).n_episodes == len(episodes)


def test_dict_observations_flatten_in_sorted_key_order():
    """Dict observations (goal-conditioned robotics) become one vector, keys sorted as
    gymnasium's FlattenObservation orders them, or the keys chosen, in the order chosen; the
    environment is flattened alike, so imported states fit it."""
    import gymnasium as gym

    from bco.errors import BcoError
    from bco.io.datasets import flat_observations

    obs = {
        "observation": np.arange(6.0).reshape(2, 3),
        "desired_goal": np.full((2, 2), 7.0),
        "achieved_goal": np.full((2, 2), 9.0),
    }
    flat = flat_observations(obs, "", "ds")
    assert flat.tolist()[0] == [9.0, 9.0, 7.0, 7.0, 0.0, 1.0, 2.0]
    picked = flat_observations(obs, "observation,desired_goal", "ds")
    assert picked.tolist()[1] == [3.0, 4.0, 5.0, 7.0, 7.0]
    with pytest.raises(BcoError, match="no key 'goal'; they have"):
        flat_observations(obs, "goal", "ds")

    space = gym.spaces.Dict({k: gym.spaces.Box(-10, 10, (v.shape[1],)) for k, v in obs.items()})
    sample = {k: v[0].astype(np.float32) for k, v in obs.items()}
    assert gym.spaces.flatten(space, sample).tolist() == flat[0].tolist()


def test_an_environment_with_dict_observations_is_flattened():
    import gymnasium as gym

    from bco.errors import BcoError

    class Goal(gym.Env):
        observation_space = gym.spaces.Dict(
            {
                "observation": gym.spaces.Box(-1, 1, (3,)),
                "desired_goal": gym.spaces.Box(-1, 1, (2,)),
            }
        )
        action_space = gym.spaces.Discrete(2)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            return {
                "observation": np.zeros(3, np.float32),
                "desired_goal": np.ones(2, np.float32),
            }, {}

        def step(self, action):
            obs, _ = self.reset()
            return obs, 0.0, False, False, {}

    gym.register("BcoTestGoal-v0", entry_point=Goal, max_episode_steps=5)
    info = EnvSpec("BcoTestGoal-v0").describe()
    assert info.obs_dim == 5
    obs, _ = EnvSpec("BcoTestGoal-v0").make().reset(seed=0)
    assert obs.tolist() == [1.0, 1.0, 0.0, 0.0, 0.0]  # desired_goal sorts before observation
    # The agent-specific features by key, as artifacts record the layout.
    assert info.obs_keys == {"desired_goal": (0, 2), "observation": (2, 5)}
    assert info.feature_indices("observation") == (2, 3, 4)
    assert info.feature_indices("observation,0") == (2, 3, 4, 0)
    assert type(info).from_dict(info.to_dict()) == info
    assert "obs_keys" not in EnvSpec("CartPole-v1").describe().to_dict()  # Box: bytes as before
    with pytest.raises(BcoError, match="or keys of the observation: desired_goal, observation"):
        info.feature_indices("goal")
    from bco.settings import InverseModelSettings

    assert InverseModelSettings(agent_features="observation,1").agent_features == "observation,1"
